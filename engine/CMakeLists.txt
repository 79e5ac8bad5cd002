# One library; every module is a folder under src/ and include/polymorph/.
file(GLOB_RECURSE POLYMORPH_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(polymorph_engine STATIC ${POLYMORPH_ENGINE_SOURCES})
add_library(polymorph::engine ALIAS polymorph_engine)
target_include_directories(polymorph_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(polymorph_engine
  PUBLIC polymorph_flags Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE draco::draco CGAL::CGAL)
# tiny_gltf.h is compiled in one TU of ours (src/io/tinygltf_impl.cpp) with Draco enabled.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/io/tinygltf_impl.cpp
  PROPERTIES COMPILE_OPTIONS "-w")
