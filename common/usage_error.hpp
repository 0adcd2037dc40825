#pragma once
// A bad argument or input, and the exit codes every program shares: a UsageError is reported
// as "<program> ...: <message>" with exit 2.
#include <stdexcept>

namespace sanrl {

// Exit codes: 0 success, 1 a failure while running, 2 bad usage or bad input.
inline constexpr int k_exit_ok = 0;
inline constexpr int k_exit_failure = 1;
inline constexpr int k_exit_usage = 2;

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace sanrl
