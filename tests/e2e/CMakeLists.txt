# The web client end to end: polymorphd + headless Chromium + playwright-core (web_client/e2e/run.mjs).
# Needs node and the client's npm packages (`npm ci` in web_client; scripts/test runs it, and builds
# the page, before ctest). run.mjs rebuilds web_client/dist when it is older than src/, and exits
# 77 (reported by ctest as skipped, with the reason in the output) only when there is no Chromium.
# Not part of sanitizer builds: it tests the page, not the engine, and is slow there.
if(POLYMORPH_SANITIZE)
  return()
endif()
find_program(POLYMORPH_NODE node)
find_program(POLYMORPH_CHROMIUM NAMES chromium chromium-browser)
set(client_dir ${CMAKE_SOURCE_DIR}/web_client)
if(POLYMORPH_NODE)
  set(e2e_command ${POLYMORPH_NODE} e2e/run.mjs)
else()
  # Fails with a message rather than disappearing from the test list.
  set(e2e_command sh -c "echo 'web_client_e2e: node not found (scripts/deps installs it)' >&2; exit 1")
endif()
set(e2e_env
  "POLYMORPH_BIN=$<TARGET_FILE:polymorphd>"
  "POLYMORPH_SHARED_DATA=${POLYMORPH_SHARED_DATA}"
  "POLYMORPH_E2E_OUT=${CMAKE_CURRENT_BINARY_DIR}/test-output")
if(POLYMORPH_CHROMIUM)
  list(APPEND e2e_env "POLYMORPH_CHROMIUM=${POLYMORPH_CHROMIUM}")
endif()
add_test(NAME web_client_e2e COMMAND ${e2e_command} WORKING_DIRECTORY ${client_dir})
set_tests_properties(web_client_e2e PROPERTIES
  ENVIRONMENT "${e2e_env}"
  LABELS e2e
  SKIP_RETURN_CODE 77
  TIMEOUT 300
  RUN_SERIAL TRUE)
