# Each subcommand is one cli/cmd_*.cpp that registers itself (see command.h).
file(GLOB POLYMORPH_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(polymorph ${POLYMORPH_CLI_SOURCES})
target_link_libraries(polymorph PRIVATE polymorph::engine)
