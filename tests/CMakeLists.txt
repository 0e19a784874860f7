include(GoogleTest)

# Helpers shared by both test binaries (temporary folders, fixtures, a scripted HTTP server).
file(GLOB TSRL_TEST_SUPPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
add_library(tsrl_test_support STATIC ${TSRL_TEST_SUPPORT_SOURCES})
target_include_directories(tsrl_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tsrl_test_support PUBLIC tsrl_core)
target_compile_definitions(tsrl_test_support PUBLIC
  TSRL_SOURCE_DIR="${CMAKE_SOURCE_DIR}" TSRL_BINARY_DIR="${CMAKE_BINARY_DIR}")

# Fast torch-free tests: one ctest entry per case.
file(GLOB_RECURSE TSRL_CORE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp)
add_executable(tsrl_core_tests ${TSRL_CORE_TEST_SOURCES})
target_include_directories(tsrl_core_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tsrl_core_tests PRIVATE tsrl_test_support GTest::gtest_main GTest::gmock)
add_dependencies(tsrl_core_tests tsrl)
gtest_discover_tests(tsrl_core_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

if(TSRL_WITH_TORCH)
  # Every process linked to libtorch pays ~1 s of start-up, so the torch tests are one entry.
  file(GLOB_RECURSE TSRL_LEARN_TEST_SOURCES CONFIGURE_DEPENDS
       ${CMAKE_CURRENT_SOURCE_DIR}/learn/*.cpp)
  if(TSRL_LEARN_TEST_SOURCES)
    add_executable(tsrl_learn_tests ${TSRL_LEARN_TEST_SOURCES})
    target_include_directories(tsrl_learn_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(tsrl_learn_tests PRIVATE tsrl_learn tsrl_test_support GTest::gtest_main
                          GTest::gmock)
    add_test(NAME tsrl_learn_tests COMMAND tsrl_learn_tests)
    set_tests_properties(tsrl_learn_tests PROPERTIES TIMEOUT 900)
  endif()
endif()
