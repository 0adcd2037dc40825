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
  stream_relay.cpp
  web_assets.cpp
  daemon.cpp)
add_library(sanrl::server ALIAS sanrl_server)
target_link_libraries(sanrl_server
  PUBLIC sanrl::api sanrl::asio
  PRIVATE sanrl::robot_kind sanrl::common Boost::program_options Threads::Threads sanrl_options)

# The dashboard bundle goes into the binary: web_embedded.cpp, generated from web/dist
# (cmake/embed.cmake, one byte array per file) and regenerated when the bundle changes; without
# SANRL_WEB, `/` is a page that says how to build it.
if(SANRL_WEB)
  sanrl_embed(
    OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_embedded.cpp
    HEADER server/web_embedded.hpp
    NAMESPACE sanrl::server::web_embedded
    COMMENT "The dashboard bundle (web/dist) as C++ arrays"
    FILES index.html ${SANRL_WEB_DIST_DIR}/index.html
          app.js ${SANRL_WEB_DIST_DIR}/app.js
          app.css ${SANRL_WEB_DIST_DIR}/app.css)
  target_sources(sanrl_server PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/web_embedded.cpp)
  add_dependencies(sanrl_server sanrl_web)
else()
  target_sources(sanrl_server PRIVATE web_none.cpp)
endif()

add_executable(sanrld main.cpp)
target_link_libraries(sanrld PRIVATE sanrl::server sanrl_options)
