# Benchmarks (Google Benchmark): every tests/bench/*_bench.cpp goes into one executable,
# polymorph_bench. Configure with the `bench` preset; run build/bench/tests/bench/polymorph_bench.
find_package(benchmark REQUIRED)
file(GLOB POLYMORPH_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
add_executable(polymorph_bench ${POLYMORPH_BENCH_SOURCES})
target_include_directories(polymorph_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../support)
target_link_libraries(polymorph_bench PRIVATE polymorph::engine benchmark::benchmark benchmark::benchmark_main)
target_compile_definitions(polymorph_bench PRIVATE POLYMORPH_SHARED_DATA="${POLYMORPH_SHARED_DATA}")
