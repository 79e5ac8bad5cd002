# The web client end to end: polymorphd + headless Chromium + playwright-core (web_client/e2e/run.mjs).
# Needs node/npm and Debian's chromium (scripts/deps); installs the client's npm packages when they
# are missing. Skipped in sanitizer builds: it tests the page, not the engine, and takes minutes there.
find_program(POLYMORPH_NPM npm)
find_program(POLYMORPH_CHROMIUM NAMES chromium chromium-browser)
if(POLYMORPH_NPM AND POLYMORPH_CHROMIUM AND NOT POLYMORPH_SANITIZE)
  set(client_dir ${CMAKE_SOURCE_DIR}/web_client)
  add_test(NAME web_client_e2e
    COMMAND sh -c "test -d node_modules/playwright-core || npm ci --no-audit --no-fund; npm run build && npm run e2e"
    WORKING_DIRECTORY ${client_dir})
  set_tests_properties(web_client_e2e PROPERTIES
    ENVIRONMENT "POLYMORPH_BIN=$<TARGET_FILE:polymorphd>;POLYMORPH_CHROMIUM=${POLYMORPH_CHROMIUM};POLYMORPH_SHARED_DATA=${POLYMORPH_SHARED_DATA}"
    LABELS e2e
    TIMEOUT 900
    RUN_SERIAL TRUE)
endif()
