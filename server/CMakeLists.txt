# sanrl::server — the Beast listener, HTTP and WebSocket sessions, the stream fan-out,
# configuration and the daemon's life; `sanrld` is its main.cpp.
find_package(Threads REQUIRED)
add_library(sanrl_server
  log.cpp
  listener.cpp
  http_session.cpp
  websocket_session.cpp
  shared_state.cpp
  daemon.cpp)
add_library(sanrl::server ALIAS sanrl_server)
target_link_libraries(sanrl_server
  PUBLIC sanrl::api
  PRIVATE sanrl::cli Boost::program_options Threads::Threads sanrl_options)

add_executable(sanrld main.cpp)
target_link_libraries(sanrld PRIVATE sanrl::server sanrl_options)
