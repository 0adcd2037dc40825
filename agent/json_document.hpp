#pragma once
// Parses a JSON document for validation: errors carry the path being read when the text
// went wrong, so even a number JSON cannot hold (1e999) is reported where it stands.
#include <string_view>

#include <nlohmann/json.hpp>

#include "agent/result.hpp"

namespace sanrl::agent {

Result<nlohmann::json> parse_json_document(std::string_view text);

}  // namespace sanrl::agent
