# tsrl_learn: the torch library (networks, PPO, the two training stages). Only files in here
# include torch headers.
file(GLOB_RECURSE TSRL_LEARN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(tsrl_learn STATIC ${TSRL_LEARN_SOURCES})
target_include_directories(tsrl_learn PUBLIC ${CMAKE_SOURCE_DIR}/lib)
target_link_libraries(tsrl_learn PUBLIC tsrl_core ${TORCH_LIBRARIES})

# Parsing torch/torch.h is three quarters of each of these files' compile time (measured: 25 of
# 33 s); precompiled once, it is parsed once per target. tsrl_learn_tests reuses this one.
if(TSRL_PRECOMPILE_TORCH)
  target_precompile_headers(tsrl_learn PRIVATE <torch/torch.h>)
endif()
