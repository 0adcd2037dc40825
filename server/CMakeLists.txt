# sanrl::server — the Beast listener, HTTP and WebSocket sessions, the stream fan-out,
# configuration and the daemon's life; `sanrld` is its main.cpp.
find_package(Threads REQUIRED)
add_library(sanrl_server
  log.cpp
  listener.cpp
  http_session.cpp
  websocket_session.cpp
  stream_channel.cpp
  shared_state.cpp
  web_assets.cpp
  daemon.cpp)
add_library(sanrl::server ALIAS sanrl_server)
target_link_libraries(sanrl_server
  PUBLIC sanrl::api
  PRIVATE sanrl::robot_kind
  PRIVATE sanrl::cli Boost::program_options Threads::Threads sanrl_options)

# The dashboard bundle goes into the binary (web_embedded.cpp.in, .incbin), rebuilt when the
# bundle changes; without SANRL_WEB, `/` is a page that says how to build it.
if(SANRL_WEB)
  configure_file(web_embedded.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/web_embedded.cpp @ONLY)
  target_sources(sanrl_server PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/web_embedded.cpp)
  set_source_files_properties(${CMAKE_CURRENT_BINARY_DIR}/web_embedded.cpp PROPERTIES
    OBJECT_DEPENDS "${SANRL_WEB_DIST_DIR}/index.html;${SANRL_WEB_DIST_DIR}/app.js;${SANRL_WEB_DIST_DIR}/app.css")
  add_dependencies(sanrl_server sanrl_web)
else()
  target_sources(sanrl_server PRIVATE web_none.cpp)
endif()

add_executable(sanrld main.cpp)
target_link_libraries(sanrld PRIVATE sanrl::server sanrl_options)
