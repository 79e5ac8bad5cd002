# polymorphd tests: the handler without sockets (server_unit_test) and the daemon over real
# sockets on 127.0.0.1 (server_e2e_test), the bad-input corpus (server_bad_input_test) and the
# HTTP handler fuzzer's regression inputs (server_fuzz_regressions_test).
foreach(name server_unit_test server_e2e_test server_bad_input_test server_fuzz_regressions_test)
  add_executable(${name} ${name}.cpp)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/../support)
  target_link_libraries(${name} PRIVATE polymorph_server draco::draco GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    POLYMORPH_SHARED_DATA="${POLYMORPH_SHARED_DATA}"
    POLYMORPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    POLYMORPHD="$<TARGET_FILE:polymorphd>")
  add_dependencies(${name} polymorphd)
  if(name STREQUAL "server_bad_input_test")
    # The bad-input corpus (Corpus/*: ~80 cases) shares one daemon with a done job, made once per
    # process: one ctest test runs it in one process (as one ctest process per case, it started
    # a daemon, uploaded and morphed for every case: minutes under ASan). The other cases of this
    # executable are discovered one by one as usual.
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-Corpus/*" PROPERTIES LABELS server TIMEOUT 600)
    add_test(NAME server_bad_input_corpus COMMAND ${name} --gtest_filter=Corpus/*)
    set_tests_properties(server_bad_input_corpus PROPERTIES LABELS server TIMEOUT 600)
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS server TIMEOUT 600)
  endif()
endforeach()

# The same morph through `polymorph morph` and through a job on polymorphd (stats, glb, Draco).
add_executable(server_parity_test server_parity_test.cpp)
target_include_directories(server_parity_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/../support)
target_link_libraries(server_parity_test PRIVATE polymorph_server GTest::gtest GTest::gtest_main)
target_compile_definitions(server_parity_test PRIVATE
  POLYMORPH_SHARED_DATA="${POLYMORPH_SHARED_DATA}"
  POLYMORPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  POLYMORPHD="$<TARGET_FILE:polymorphd>"
  POLYMORPH_CLI="$<TARGET_FILE:polymorph>")
add_dependencies(server_parity_test polymorphd polymorph)
gtest_discover_tests(server_parity_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS server TIMEOUT 600)
