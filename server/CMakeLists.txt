# polymorphd: the request handler, store and sessions as a library (tests link it without
# sockets), and the daemon.
find_package(PostgreSQL REQUIRED)  # libpq (Debian: libpq-dev)

file(GLOB POLYMORPH_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM POLYMORPH_SERVER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)

# The PostgreSQL schema migrations (migrations/NNN_*.sql), embedded as C++ raw strings.
file(GLOB POLYMORPH_MIGRATIONS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/migrations/*.sql)
set(POLYMORPH_MIGRATIONS_CPP ${CMAKE_CURRENT_BINARY_DIR}/pg_migrations.cpp)
add_custom_command(OUTPUT ${POLYMORPH_MIGRATIONS_CPP}
  COMMAND ${CMAKE_COMMAND} -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/migrations -DOUT=${POLYMORPH_MIGRATIONS_CPP}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  DEPENDS ${POLYMORPH_MIGRATIONS} ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  COMMENT "Embedding server/migrations/*.sql")

add_library(polymorph_server STATIC ${POLYMORPH_SERVER_SOURCES} ${POLYMORPH_MIGRATIONS_CPP})
target_include_directories(polymorph_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(polymorph_server PUBLIC polymorph::engine Boost::boost SQLite::SQLite3 PostgreSQL::PostgreSQL Threads::Threads
  PRIVATE draco::draco)
target_compile_definitions(polymorph_server PUBLIC BOOST_BEAST_USE_STD_STRING_VIEW
  PRIVATE POLYMORPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

add_executable(polymorphd main.cpp)
target_link_libraries(polymorphd PRIVATE polymorph_server)
