#pragma once
// sanrld: configuration, wiring and the life of the daemon. main.cpp only calls run_daemon.
#include <string>
#include <vector>

namespace sanrl::server {

int run_daemon(const std::vector<std::string>& args);

}  // namespace sanrl::server
