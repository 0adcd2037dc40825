#pragma once
// How a request fails: an HTTP status, a stable code, a message and the field it names. The
// same shape whatever the layer that found the problem (api/requests, api/worlds, the host).
#include <string>
#include <utility>

#include "agent/result.hpp"

namespace sanrl::api {

struct ApiError {
  int status = 400;
  std::string code;
  std::string message;
  std::string path;  // the JSON path of the field, "" for the whole body
};

template <class T>
using Expected = agent::Result<T, ApiError>;

// 400: the body is not what the contract allows (a type, a range, an unknown key).
inline ApiError bad_request(std::string path, std::string message) {
  return {400, "bad_request", std::move(message), std::move(path)};
}
// 400 from a JsonChecker's first error: the checker's "(document)" is the whole body.
inline ApiError bad_request(const agent::Error& e) { return bad_request(e.path == "(document)" ? "" : e.path, e.message); }
// 404: what the request or its body names does not exist; path: the body's field that named it.
inline ApiError not_found(std::string what, std::string path = "") {
  return {404, "not_found", std::move(what), std::move(path)};
}
// 409: the name is taken, or the agent's state forbids it now (an active run).
inline ApiError conflict(std::string what, std::string path = "") {
  return {409, "conflict", std::move(what), std::move(path)};
}
// 422: a well-formed document that does not hold together (a network, a map, a world).
inline ApiError invalid(std::string path, std::string message) {
  return {422, "invalid_document", std::move(message), std::move(path)};
}
// 503: the daemon is shutting down.
inline ApiError unavailable(std::string message) { return {503, "unavailable", std::move(message), ""}; }

}  // namespace sanrl::api
