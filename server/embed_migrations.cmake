# Writes the C++ source that embeds server/migrations/NNN_*.sql (run at build time by
# server/CMakeLists.txt): pg_migrations() in pg_schema.h lists them in version order.
#   cmake -DDIR=<migrations folder> -DOUT=<generated .cpp> -P embed_migrations.cmake
file(GLOB files RELATIVE ${DIR} ${DIR}/[0-9][0-9][0-9]_*.sql)
list(SORT files)
set(body "")
foreach(f ${files})
  string(SUBSTRING ${f} 0 3 version)
  math(EXPR version "${version}")  # drop leading zeros
  file(READ ${DIR}/${f} sql)
  string(FIND "${sql}" ")polymorph_sql\"" clash)
  if(NOT clash EQUAL -1)
    message(FATAL_ERROR "${f} contains the raw-string delimiter )polymorph_sql\"")
  endif()
  string(APPEND body "      {${version}, \"${f}\", R\"polymorph_sql(${sql})polymorph_sql\"},\n")
endforeach()
file(WRITE ${OUT}.tmp "// Generated from server/migrations/*.sql by server/embed_migrations.cmake: do not edit.
#include \"pg_schema.h\"

namespace polymorph::server::pg {

const std::vector<Migration>& migrations() {
  static const std::vector<Migration> m = {
${body}  };
  return m;
}

}  // namespace polymorph::server::pg
")
file(COPY_FILE ${OUT}.tmp ${OUT} ONLY_IF_DIFFERENT)
file(REMOVE ${OUT}.tmp)
