# Benchmarks (Google Benchmark). Every tests/bench/*_bench.cpp goes into one executable,
# polymorph_bench; the CGAL peers (peers.cpp, on polymorph_cgal_peer from peer.cmake) are a
# second one, polymorph_peer_bench, so the engine benchmarks never wait for CGAL to compile.
# Configure with the `bench` preset; tests/bench/run builds and runs both.
find_package(benchmark REQUIRED)
file(GLOB POLYMORPH_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
add_executable(polymorph_bench ${POLYMORPH_BENCH_SOURCES})
target_include_directories(polymorph_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../support)
target_link_libraries(polymorph_bench PRIVATE polymorph::engine benchmark::benchmark benchmark::benchmark_main)
target_compile_definitions(polymorph_bench PRIVATE POLYMORPH_SHARED_DATA="${POLYMORPH_SHARED_DATA}")

add_executable(polymorph_peer_bench ${CMAKE_CURRENT_SOURCE_DIR}/peers.cpp)
target_include_directories(polymorph_peer_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../support)
target_link_libraries(polymorph_peer_bench PRIVATE polymorph_cgal_peer benchmark::benchmark benchmark::benchmark_main)
target_compile_definitions(polymorph_peer_bench PRIVATE POLYMORPH_SHARED_DATA="${POLYMORPH_SHARED_DATA}")
