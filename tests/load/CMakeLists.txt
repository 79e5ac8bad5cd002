# Load test of polymorphd (tests/load/load.py, python3 stdlib). The full run (50 clients, 60 s)
# is on demand; ctest runs a short smoke variant that must have no errors.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND AND TARGET polymorphd)
  add_test(NAME load_smoke
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/load.py --polymorphd $<TARGET_FILE:polymorphd>
            --data ${POLYMORPH_SHARED_DATA} --clients 10 --seconds 5 --min-ok 10)
  set_tests_properties(load_smoke PROPERTIES LABELS "server;load" TIMEOUT 300)
endif()
