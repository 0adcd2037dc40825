# sanrl_npm_ci(TARGET COMMENT): `npm ci` of the current source directory's package.json and
# package-lock.json (pinned, whole tree) into the current build directory, as part of ALL.
# Sets SANRL_NPM_STAMP in the caller's scope, for commands that need the packages.
function(sanrl_npm_ci target comment)
  set(stamp ${CMAKE_CURRENT_BINARY_DIR}/node_modules.stamp)
  add_custom_command(
    OUTPUT ${stamp}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/package.json
            ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json ${CMAKE_CURRENT_BINARY_DIR}
    COMMAND ${SANRL_NPM_EXECUTABLE} ci --no-audit --no-fund
    COMMAND ${CMAKE_COMMAND} -E touch ${stamp}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    COMMENT "npm ci: ${comment}"
    VERBATIM)
  add_custom_target(${target} ALL DEPENDS ${stamp})
  set(SANRL_NPM_STAMP ${stamp} PARENT_SCOPE)
endfunction()
