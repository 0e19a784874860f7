# Benchmarks: `make bench` builds the target tsrl_benchmarks; neither make nor make test does.
# Each records its headline figures in build/bench/results.csv (name,value,unit).
add_library(tsrl_bench_results STATIC bench_results.cpp)
target_include_directories(tsrl_bench_results PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tsrl_bench_results PUBLIC tsrl_core)

add_executable(tsrl_bench_preprocess preprocess_bench.cpp)
target_link_libraries(tsrl_bench_preprocess PRIVATE tsrl_bench_results)
add_dependencies(tsrl_bench_preprocess tsrl)

add_executable(tsrl_bench_core core_sim_bench.cpp)
target_link_libraries(tsrl_bench_core PRIVATE tsrl_bench_results benchmark::benchmark)

add_executable(tsrl_bench_kernels core_kernels_bench.cpp)
target_link_libraries(tsrl_bench_kernels PRIVATE tsrl_bench_results benchmark::benchmark)

set(TSRL_BENCH_TARGETS tsrl_bench_preprocess tsrl_bench_core tsrl_bench_kernels)
if(TSRL_WITH_TORCH)
  add_executable(tsrl_bench_learn learn_bench.cpp flop_floor.cpp)
  target_link_libraries(tsrl_bench_learn PRIVATE tsrl_bench_results tsrl_learn benchmark::benchmark)
  list(APPEND TSRL_BENCH_TARGETS tsrl_bench_learn)
endif()

set_target_properties(${TSRL_BENCH_TARGETS} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
add_dependencies(tsrl_benchmarks ${TSRL_BENCH_TARGETS})
