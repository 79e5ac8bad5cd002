# polymorphd: the request handler, store and sessions as a library (tests link it without
# sockets), and the daemon.
file(GLOB POLYMORPH_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM POLYMORPH_SERVER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(polymorph_server STATIC ${POLYMORPH_SERVER_SOURCES})
target_include_directories(polymorph_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(polymorph_server PUBLIC polymorph::engine Boost::boost SQLite::SQLite3 Threads::Threads
  PRIVATE draco::draco)
target_compile_definitions(polymorph_server PUBLIC BOOST_BEAST_USE_STD_STRING_VIEW
  PRIVATE POLYMORPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

add_executable(polymorphd main.cpp)
target_link_libraries(polymorphd PRIVATE polymorph_server)
