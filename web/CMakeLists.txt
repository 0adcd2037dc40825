# sanrl_web: the browser dashboard sanrld serves at `/`, plain JavaScript bundled by esbuild with
# uPlot and Cytoscape.js (all pinned with their whole dependency tree in package-lock.json).
# `npm ci` installs them into this directory of the build tree, then build.mjs writes
# dist/index.html, dist/app.js and dist/app.css there, which sanrld embeds (server/CMakeLists.txt).
# SANRL_WEB_DIST_DIR tells the parent where they are.
find_program(SANRL_NODE_EXECUTABLE NAMES node nodejs DOC "Node.js, to build the dashboard (web) and for tests/roslib, tests/web")
find_program(SANRL_NPM_EXECUTABLE NAMES npm DOC "npm, to install the dashboard's build dependencies (web)")

if(NOT SANRL_NODE_EXECUTABLE OR NOT SANRL_NPM_EXECUTABLE)
  message(FATAL_ERROR "node and npm are required to build the dashboard (node: ${SANRL_NODE_EXECUTABLE}, npm: "
                      "${SANRL_NPM_EXECUTABLE}); docker/install-deps.sh installs them. Or configure with "
                      "-DSANRL_WEB=OFF for a sanrld without its dashboard.")
endif()

include(${PROJECT_SOURCE_DIR}/cmake/npm.cmake)
sanrl_npm_ci(sanrl_web_node_modules "esbuild, uPlot and Cytoscape.js for the dashboard")
set(web_stamp ${SANRL_NPM_STAMP})

# The sources live here, the packages in the build tree: build.mjs finds them through NODE_PATH.
set(web_dist ${CMAKE_CURRENT_BINARY_DIR}/dist)
file(GLOB web_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*)
add_custom_command(
  OUTPUT ${web_dist}/index.html ${web_dist}/app.js ${web_dist}/app.css
  COMMAND ${CMAKE_COMMAND} -E env NODE_PATH=${CMAKE_CURRENT_BINARY_DIR}/node_modules
          ${SANRL_NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/build.mjs ${web_dist}
  DEPENDS ${web_stamp} ${CMAKE_CURRENT_SOURCE_DIR}/build.mjs ${web_sources}
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
  COMMENT "esbuild: the dashboard bundle (web/dist)"
  VERBATIM)
add_custom_target(sanrl_web ALL DEPENDS ${web_dist}/index.html ${web_dist}/app.js ${web_dist}/app.css)
add_dependencies(sanrl_web sanrl_web_node_modules)

set(SANRL_WEB_DIST_DIR ${web_dist} PARENT_SCOPE)
