#pragma once
// Expected failures (a bad network file, a bad priority) are values, not exceptions.
#include <string>
#include <utility>
#include <variant>

namespace sanrl::agent {

// An error that names where it happened: `modules[1].pre[0]: unknown condition "Enemi"`.
struct Error {
  std::string path;     // JSON-path-like location, empty for the whole document
  std::string message;  // what is wrong there

  [[nodiscard]] std::string what() const { return path.empty() ? message : path + ": " + message; }
};

// A value or the error that stopped it, like std::expected (C++23). E is Error here; the API
// layer's ApiError adds an HTTP status and code (api/errors.hpp).
template <class T, class E = Error>
class Result {
 public:
  Result(T value) : v_(std::move(value)) {}  // NOLINT: implicit, like std::expected
  Result(E error) : v_(std::move(error)) {}  // NOLINT

  [[nodiscard]] bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  [[nodiscard]] T& value() & { return std::get<0>(v_); }
  [[nodiscard]] const T& value() const& { return std::get<0>(v_); }
  [[nodiscard]] T&& value() && { return std::get<0>(std::move(v_)); }
  [[nodiscard]] const E& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, E> v_;
};

}  // namespace sanrl::agent
