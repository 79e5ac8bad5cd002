# libFuzzer harnesses (clang only): cmake --preset fuzz && cmake --build --preset fuzz
# Each harness_*.cpp becomes fuzz_<name>; seeds come from ../shared/data and tests/fuzz/corpus/.
file(GLOB POLYMORPH_FUZZ_HARNESSES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/harness_*.cpp)
foreach(src ${POLYMORPH_FUZZ_HARNESSES})
  get_filename_component(stem ${src} NAME_WE)
  string(REPLACE "harness_" "fuzz_" name ${stem})
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE polymorph::engine)
  if(TARGET polymorph_server)
    target_link_libraries(${name} PRIVATE polymorph_server)
  endif()
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()
