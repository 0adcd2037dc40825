#include "server/daemon.hpp"

int main(int argc, char** argv) { return sanrl::server::run_daemon({argv + 1, argv + argc}); }
