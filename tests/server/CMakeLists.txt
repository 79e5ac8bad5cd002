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

# The store and server suites again on PostgreSQL (ctest names pg.<Suite>.<case>, label
# postgresql): one throwaway cluster for all of them (tests/server/pg_cluster: initdb + pg_ctl
# in a temp folder, as the postgres user when run as root), a database per data dir. Without the
# PostgreSQL server binaries a skipped test says so.
set(POLYMORPH_PG_STATE ${CMAKE_CURRENT_BINARY_DIR}/pg-cluster)
file(GLOB POLYMORPH_PG_INITDB /usr/lib/postgresql/*/bin/initdb)
find_program(POLYMORPH_INITDB_ON_PATH initdb)
if(POLYMORPH_PG_INITDB OR POLYMORPH_INITDB_ON_PATH)
  add_test(NAME pg_cluster_start COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/pg_cluster start ${POLYMORPH_PG_STATE})
  set_tests_properties(pg_cluster_start PROPERTIES FIXTURES_SETUP pg_cluster LABELS "server;postgresql" TIMEOUT 120)
  add_test(NAME pg_cluster_stop COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/pg_cluster stop ${POLYMORPH_PG_STATE})
  set_tests_properties(pg_cluster_stop PROPERTIES FIXTURES_CLEANUP pg_cluster LABELS "server;postgresql" TIMEOUT 120)
  set(POLYMORPH_PG_TEST_PROPERTIES
    ENVIRONMENT POLYMORPH_TEST_PG_STATE=${POLYMORPH_PG_STATE} FIXTURES_REQUIRED pg_cluster LABELS postgresql TIMEOUT 600)
  gtest_discover_tests(server_unit_test TEST_PREFIX pg. DISCOVERY_TIMEOUT 60 PROPERTIES ${POLYMORPH_PG_TEST_PROPERTIES})
  gtest_discover_tests(server_e2e_test TEST_PREFIX pg. DISCOVERY_TIMEOUT 60 PROPERTIES ${POLYMORPH_PG_TEST_PROPERTIES})
  gtest_discover_tests(server_bad_input_test TEST_PREFIX pg. DISCOVERY_TIMEOUT 60 TEST_FILTER "-Corpus/*"
    PROPERTIES ${POLYMORPH_PG_TEST_PROPERTIES})
  add_test(NAME pg.server_bad_input_corpus COMMAND server_bad_input_test --gtest_filter=Corpus/*)
  set_tests_properties(pg.server_bad_input_corpus PROPERTIES ${POLYMORPH_PG_TEST_PROPERTIES})

  # PostgreSQL only: wrappers, migrations, start-up errors, the job board on two nodes, a
  # database lost under a running daemon (a cluster of its own).
  add_executable(server_pg_test server_pg_test.cpp)
  target_include_directories(server_pg_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/../support)
  target_link_libraries(server_pg_test PRIVATE polymorph_server GTest::gtest GTest::gtest_main)
  target_compile_definitions(server_pg_test PRIVATE
    POLYMORPH_SHARED_DATA="${POLYMORPH_SHARED_DATA}"
    POLYMORPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    POLYMORPHD="$<TARGET_FILE:polymorphd>"
    POLYMORPH_PG_CLUSTER="${CMAKE_CURRENT_SOURCE_DIR}/pg_cluster")
  add_dependencies(server_pg_test polymorphd)
  gtest_discover_tests(server_pg_test TEST_PREFIX pg. DISCOVERY_TIMEOUT 60 PROPERTIES ${POLYMORPH_PG_TEST_PROPERTIES})

  # Three nodes on one database: kill -9, SIGSTOP past the lease, a stream across nodes.
  add_executable(server_pg_cluster_test server_pg_cluster_test.cpp)
  target_include_directories(server_pg_cluster_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(server_pg_cluster_test PRIVATE polymorph_server GTest::gtest GTest::gtest_main)
  target_compile_definitions(server_pg_cluster_test PRIVATE
    POLYMORPH_SHARED_DATA="${POLYMORPH_SHARED_DATA}"
    POLYMORPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    POLYMORPHD="$<TARGET_FILE:polymorphd>")
  add_dependencies(server_pg_cluster_test polymorphd)
  gtest_discover_tests(server_pg_cluster_test TEST_PREFIX pg. DISCOVERY_TIMEOUT 60 PROPERTIES ${POLYMORPH_PG_TEST_PROPERTIES})
else()
  add_test(NAME pg.suites_skipped
    COMMAND sh -c "echo 'PostgreSQL server binaries (initdb) not found: the pg.* server suites cannot run; install postgresql (scripts/deps)'; exit 77")
  set_tests_properties(pg.suites_skipped PROPERTIES SKIP_RETURN_CODE 77 LABELS "server;postgresql")
endif()
