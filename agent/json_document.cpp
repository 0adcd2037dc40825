#include "agent/json_document.hpp"

#include <string>
#include <vector>

namespace sanrl::agent {
namespace {

using nlohmann::json;

// Builds the DOM like nlohmann's own parser, keeping the path of the value being read.
class PathTrackingBuilder final : public nlohmann::json_sax<json> {
 public:
  json root;
  std::optional<Error> error;

  bool null() override { return put(nullptr); }
  bool boolean(bool v) override { return put(v); }
  bool number_integer(number_integer_t v) override { return put(v); }
  bool number_unsigned(number_unsigned_t v) override { return put(v); }
  bool number_float(number_float_t v, const string_t&) override { return put(v); }
  bool string(string_t& v) override { return put(std::move(v)); }
  bool binary(binary_t& v) override { return put(json::binary(std::move(v))); }

  bool start_object(std::size_t) override { return open(json::object()); }
  bool key(string_t& k) override {
    auto& f = frames_.back();
    f.key = k;
    // JSON allows a key twice and nlohmann keeps the last: refused, since the writer meant one
    // of them and a later check would name the wrong place.
    if (f.container->contains(k)) {
      error = Error{path(), "duplicate key " + json(k).dump(-1, ' ', false, json::error_handler_t::replace)};
      return false;
    }
    return true;
  }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override { return open(json::array()); }
  bool end_array() override { return close(); }

  bool parse_error(std::size_t position, const std::string& token, const nlohmann::detail::exception& ex) override {
    std::string what = ex.what();
    if (auto pos = what.find("] "); pos != std::string::npos) what = what.substr(pos + 2);
    if (ex.id == 406) {
      // Appended piecewise: GCC 12 warns falsely (-Wrestrict) on the chained operator+.
      what = "number out of range: ";
      what.append(token).append(" (numbers must be finite)");
    } else if (auto pos = what.find("syntax error"); pos != std::string::npos) {
      what = what.substr(pos);
    }
    std::string message = "not valid JSON (";
    message.append(where(position)).append("): ").append(what);
    error = Error{path(), std::move(message)};
    return false;
  }

  void set_text(std::string_view text) { text_ = text; }

 private:
  struct Frame {
    json* container;
    std::string key;  // objects: the key being read
  };

  bool put(json value) {
    if (frames_.empty()) {
      root = std::move(value);
      return true;
    }
    auto& f = frames_.back();
    if (f.container->is_object()) {
      (*f.container)[f.key] = std::move(value);
    } else {
      f.container->push_back(std::move(value));
    }
    return true;
  }
  bool open(json value) {
    json* slot = nullptr;
    if (frames_.empty()) {
      root = std::move(value);
      slot = &root;
    } else {
      auto& f = frames_.back();
      if (f.container->is_object()) {
        slot = &((*f.container)[f.key] = std::move(value));
      } else {
        f.container->push_back(std::move(value));
        slot = &f.container->back();
      }
    }
    frames_.push_back({slot, {}});
    // Deeper than any document of ours: refused before its path (every level in it) grows large.
    if (frames_.size() > k_max_depth) {
      error = Error{"", "nested deeper than " + std::to_string(k_max_depth) + " levels"};
      return false;
    }
    return true;
  }
  static constexpr std::size_t k_max_depth = 256;
  bool close() {
    frames_.pop_back();
    return true;
  }

  // The path of the value being read: `goals[0].priority`.
  std::string path() const {
    std::string p;
    for (std::size_t i = 0; i < frames_.size(); ++i) {
      const auto& f = frames_[i];
      if (f.container->is_object()) {
        if (f.key.empty()) break;
        if (!p.empty()) p += '.';
        p += f.key;
      } else {
        // An outer array's element being read is its last; the innermost one's is the next.
        const bool innermost = i + 1 == frames_.size();
        const std::size_t size = f.container->size();
        p += '[';
        p += std::to_string(innermost ? size : size - 1);
        p += ']';
      }
    }
    return p;
  }

  std::string where(std::size_t position) const {
    std::size_t line = 1, column = 1;
    const std::size_t end = std::min(position == 0 ? 0 : position - 1, text_.size());
    for (std::size_t i = 0; i < end; ++i) {
      if (text_[i] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    return "line " + std::to_string(line) + ", column " + std::to_string(column);
  }

  std::vector<Frame> frames_;
  std::string_view text_;
};

}  // namespace

Result<json> parse_json_document(std::string_view text) {
  PathTrackingBuilder builder;
  builder.set_text(text);
  const bool ok = json::sax_parse(text.begin(), text.end(), &builder, json::input_format_t::json, true);
  if (!ok || builder.error) {
    if (builder.error) return *builder.error;
    return Error{"", "not valid JSON"};
  }
  return std::move(builder.root);
}

}  // namespace sanrl::agent
