# CGAL peers of the mapping and overlay stages (tests/bench/cgal_peer.h): one static library,
# so CGAL's heavy headers are compiled in one TU, shared by the peer benchmark (bench preset)
# and the overlay oracle test (every preset; a fast ctest on a small real pair).
# Included from tests/CMakeLists.txt.
add_library(polymorph_cgal_peer STATIC ${CMAKE_CURRENT_LIST_DIR}/cgal_peer.cpp)
target_include_directories(polymorph_cgal_peer PUBLIC ${CMAKE_CURRENT_LIST_DIR})
target_link_libraries(polymorph_cgal_peer PUBLIC polymorph::engine PRIVATE CGAL::CGAL)
# Surface_mesh_parameterization's default solver is Eigen's (Eigen3 comes with the engine).
target_compile_definitions(polymorph_cgal_peer PRIVATE CGAL_EIGEN3_ENABLED)
if(POLYMORPH_SANITIZE)
  # CGAL's Arrangement_2 iterators downcast Arr_face* to the arrangement's Face*, which UBSan's
  # vptr check reports (CGAL/cgal issues 5241 and 9140); everything else stays checked.
  set_source_files_properties(${CMAKE_CURRENT_LIST_DIR}/cgal_peer.cpp PROPERTIES COMPILE_OPTIONS -fno-sanitize=vptr)
endif()

add_executable(overlay_oracle_test ${CMAKE_CURRENT_LIST_DIR}/overlay_oracle_test.cpp)
target_include_directories(overlay_oracle_test PRIVATE ${CMAKE_CURRENT_LIST_DIR}/../support)
target_link_libraries(overlay_oracle_test PRIVATE polymorph_cgal_peer GTest::gtest GTest::gtest_main)
target_compile_definitions(overlay_oracle_test PRIVATE
  POLYMORPH_SHARED_DATA="${POLYMORPH_SHARED_DATA}"
  POLYMORPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(overlay_oracle_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS engine)
