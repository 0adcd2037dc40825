# web.dashboard: the dashboard in Debian's Chromium (headless), driven by playwright-core (the npm
# package, pinned with package-lock.json; it downloads no browser), against a real sanrld that
# serves the freshly built bundle (--web-dir). `npm ci` installs playwright-core into this
# directory of the build tree as part of ALL. Screenshots land in artefacts/ here.
find_program(SANRL_NODE_EXECUTABLE NAMES node nodejs DOC "Node.js, for the dashboard test (tests/web)")
find_program(SANRL_NPM_EXECUTABLE NAMES npm DOC "npm, to install playwright-core for its test (tests/web)")
find_program(SANRL_CHROMIUM_EXECUTABLE NAMES chromium chromium-browser DOC "Chromium, for the dashboard test (tests/web)")

set(web_test_missing "")
if(NOT SANRL_NODE_EXECUTABLE OR NOT SANRL_NPM_EXECUTABLE)
  set(web_test_missing "node and npm are required for web.dashboard (node: ${SANRL_NODE_EXECUTABLE}, npm: ${SANRL_NPM_EXECUTABLE}); docker/install-deps.sh installs them, then reconfigure")
elseif(NOT SANRL_CHROMIUM_EXECUTABLE)
  set(web_test_missing "Chromium is required for web.dashboard (apt-get install chromium; docker/install-deps.sh installs it), then reconfigure")
elseif(NOT SANRL_WEB_DIST_DIR)
  set(web_test_missing "web.dashboard tests the dashboard, which this build leaves out (SANRL_WEB=OFF)")
endif()
if(web_test_missing)
  # Not a silent skip: the test exists and fails, saying why.
  message(WARNING "${web_test_missing}")
  add_test(NAME web.dashboard COMMAND ${CMAKE_COMMAND} -E echo "FAIL: ${web_test_missing}")
  set_tests_properties(web.dashboard PROPERTIES FAIL_REGULAR_EXPRESSION "FAIL: " LABELS web)
  return()
endif()

include(${PROJECT_SOURCE_DIR}/cmake/npm.cmake)
sanrl_npm_ci(web_test_node_modules "playwright-core for web.dashboard")

add_test(NAME web.dashboard
         COMMAND ${SANRL_NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard_test.mjs $<TARGET_FILE:sanrld>
                 ${SANRL_WEB_DIST_DIR} ${CMAKE_CURRENT_BINARY_DIR}/artefacts)
set_tests_properties(web.dashboard PROPERTIES
  TIMEOUT 300
  LABELS web
  ENVIRONMENT "NODE_PATH=${CMAKE_CURRENT_BINARY_DIR}/node_modules;SANRL_CHROMIUM=${SANRL_CHROMIUM_EXECUTABLE};SANRL_SIMBOT=$<TARGET_FILE:sanrl-simbot>")

# web.watch: a 100,000-episode training run at pace max watched for a minute (Release only, label
# long: the long checks run in one preset).
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  add_test(NAME web.watch
           COMMAND ${SANRL_NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard_test.mjs $<TARGET_FILE:sanrld>
                   ${SANRL_WEB_DIST_DIR} ${CMAKE_CURRENT_BINARY_DIR}/artefacts watch)
  set_tests_properties(web.watch PROPERTIES
    TIMEOUT 300
    LABELS "web;long"
    ENVIRONMENT "NODE_PATH=${CMAKE_CURRENT_BINARY_DIR}/node_modules;SANRL_CHROMIUM=${SANRL_CHROMIUM_EXECUTABLE}")
endif()
