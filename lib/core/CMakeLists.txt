# The presets are embedded so `tsrl` runs without the source tree; experiments/configs stays
# the one place the defaults are written down.
set(TSRL_PRESETS hangzhou shanghai paper-literal hangzhou_contended)
set(TSRL_EMBEDDED_CPP ${CMAKE_BINARY_DIR}/generated/embedded_presets.cpp)
set(TSRL_PRESET_FILES)
foreach(preset ${TSRL_PRESETS})
  list(APPEND TSRL_PRESET_FILES ${CMAKE_SOURCE_DIR}/experiments/configs/${preset}.yaml)
endforeach()
string(REPLACE ";" "," TSRL_PRESET_LIST "${TSRL_PRESETS}")
add_custom_command(OUTPUT ${TSRL_EMBEDDED_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${TSRL_EMBEDDED_CPP} -DPRESETS=${TSRL_PRESET_LIST}
          -DCONFIG_DIR=${CMAKE_SOURCE_DIR}/experiments/configs
          -P ${CMAKE_SOURCE_DIR}/cmake/embed_presets.cmake
  DEPENDS ${TSRL_PRESET_FILES} ${CMAKE_SOURCE_DIR}/cmake/embed_presets.cmake
  COMMENT "embedding config presets")

# The replay page (lib/core/replay/site) is embedded the same way, so `tsrl replay` writes a
# site without the source tree.
set(TSRL_REPLAY_SITE_FILES index.html replay.js replay.css)
set(TSRL_REPLAY_SITE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/replay/site)
set(TSRL_REPLAY_SITE_CPP ${CMAKE_BINARY_DIR}/generated/embedded_replay_site.cpp)
list(TRANSFORM TSRL_REPLAY_SITE_FILES PREPEND ${TSRL_REPLAY_SITE_DIR}/
     OUTPUT_VARIABLE TSRL_REPLAY_SITE_PATHS)
string(REPLACE ";" "," TSRL_REPLAY_SITE_LIST "${TSRL_REPLAY_SITE_FILES}")
add_custom_command(OUTPUT ${TSRL_REPLAY_SITE_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${TSRL_REPLAY_SITE_CPP} -DFILES=${TSRL_REPLAY_SITE_LIST}
          -DSITE_DIR=${TSRL_REPLAY_SITE_DIR}
          -P ${CMAKE_SOURCE_DIR}/cmake/embed_replay_site.cmake
  DEPENDS ${TSRL_REPLAY_SITE_PATHS} ${CMAKE_SOURCE_DIR}/cmake/embed_replay_site.cmake
  COMMENT "embedding the replay page")

# tsrl_core: everything that does not need libtorch (data, config, weather, simulator,
# heuristic and exported-network dispatchers, evaluation, tables). Its test binary is fast.
file(GLOB_RECURSE TSRL_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(tsrl_core STATIC ${TSRL_CORE_SOURCES} ${TSRL_BUILD_INFO_CPP} ${TSRL_EMBEDDED_CPP}
            ${TSRL_REPLAY_SITE_CPP})
add_dependencies(tsrl_core tsrl_build_info)
# Position-independent so that the Python module (a shared object) can link it.
set_target_properties(tsrl_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(tsrl_core PUBLIC ${CMAKE_SOURCE_DIR}/lib)
target_link_libraries(tsrl_core
  PUBLIC yaml-cpp Threads::Threads spdlog::spdlog fmt::fmt
  PRIVATE nlohmann_json::nlohmann_json CURL::libcurl OpenSSL::Crypto ${CMAKE_DL_LIBS})
