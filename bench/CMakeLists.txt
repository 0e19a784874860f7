# Benchmarks (make bench), never part of make test. Each records its headline figures in
# build/bench/results.csv (name,value,unit).
add_library(tsrl_bench_results STATIC bench_results.cpp)
target_include_directories(tsrl_bench_results PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tsrl_bench_results PUBLIC tsrl_core)

add_executable(tsrl_bench_preprocess preprocess_bench.cpp)
target_link_libraries(tsrl_bench_preprocess PRIVATE tsrl_bench_results)
add_dependencies(tsrl_bench_preprocess tsrl)

add_executable(tsrl_bench_core core_sim_bench.cpp)
target_link_libraries(tsrl_bench_core PRIVATE tsrl_bench_results benchmark::benchmark)

set_target_properties(tsrl_bench_preprocess tsrl_bench_core PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
