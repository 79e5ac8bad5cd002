find_package(GTest REQUIRED)
include(GoogleTest)

# tests/engine/<module>_test.cpp: one executable per file, each case listed by ctest.
file(GLOB POLYMORPH_ENGINE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/engine/*_test.cpp)
foreach(src ${POLYMORPH_ENGINE_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_link_libraries(${name} PRIVATE polymorph::engine GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    POLYMORPH_SHARED_DATA="${POLYMORPH_SHARED_DATA}"
    POLYMORPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    POLYMORPH_CLI="$<TARGET_FILE:polymorph>")
  add_dependencies(${name} polymorph)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS engine)
endforeach()

# The engine's shape (docs/ARCHITECTURE.md, "Shape of the code"): functions <= 150 lines, files
# <= 800 lines, no include cycle between engine modules.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME engine_structure
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/structure/check_structure.py --root ${CMAKE_SOURCE_DIR})
set_tests_properties(engine_structure PROPERTIES LABELS engine)

# CGAL peer library and the overlay oracle test (tests/bench/peer.cmake).
include(${CMAKE_CURRENT_SOURCE_DIR}/bench/peer.cmake)

# tests/cli/*.sh style checks and server tests add themselves here.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/server/CMakeLists.txt AND TARGET polymorphd)
  add_subdirectory(server)
  add_subdirectory(load)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/e2e/CMakeLists.txt AND TARGET polymorphd)
  add_subdirectory(e2e)
endif()
if(POLYMORPH_BUILD_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
