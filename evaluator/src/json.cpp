#include "navsafe/evaluator/json.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <nlohmann/json.hpp>
#include <utility>
#include <vector>

namespace navsafe {
namespace eval {

JsonValue JsonValue::Number(double v) {
  JsonValue j;
  j.type_ = kNumber;
  j.number_ = v;
  return j;
}
JsonValue JsonValue::String(std::string v) {
  JsonValue j;
  j.type_ = kString;
  j.string_ = std::move(v);
  return j;
}
JsonValue JsonValue::Bool(bool v) {
  JsonValue j;
  j.type_ = kBool;
  j.bool_ = v;
  return j;
}

const JsonValue* JsonValue::Find(const std::string& key) const {
  if (type_ != kObject) return nullptr;
  for (const auto& kv : object_)
    if (kv.first == key) return &kv.second;
  return nullptr;
}

double JsonValue::NumberOr(const std::string& key, double def) const {
  const JsonValue* v = Find(key);
  return v && v->is_number() ? v->number() : def;
}
std::string JsonValue::StringOr(const std::string& key, const std::string& def) const {
  const JsonValue* v = Find(key);
  return v && v->is_string() ? v->str() : def;
}
bool JsonValue::BoolOr(const std::string& key, bool def) const {
  const JsonValue* v = Find(key);
  return v && v->type() == kBool ? v->boolean() : def;
}

namespace {

// NaN, Infinity and -Infinity (Python's json module writes them) are not
// JSON; nlohmann-json refuses them. Outside strings they are swapped for
// strings that no file of ours holds (a private-use code point first), which
// FromNlohmann turns back into numbers. `shifts` maps offsets in the
// rewritten text back to the original: (rewritten offset, bytes added so far).
constexpr const char* kNanMark = "\xee\x80\x80NaN";         // U+E000 "NaN"
constexpr const char* kInfMark = "\xee\x80\x80Infinity";    // U+E000 "Infinity"
constexpr const char* kNinfMark = "\xee\x80\x80-Infinity";  // U+E000 "-Infinity"

bool Rewrite(const std::string& t, std::string* out,
             std::vector<std::pair<size_t, size_t>>* shifts) {
  bool changed = false;
  bool in_string = false;
  size_t added = 0;
  out->clear();
  out->reserve(t.size() + 16);
  for (size_t i = 0; i < t.size(); ++i) {
    const char c = t[i];
    if (in_string) {
      out->push_back(c);
      if (c == '\\' && i + 1 < t.size()) {
        out->push_back(t[++i]);
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
      out->push_back(c);
      continue;
    }
    const char* mark = nullptr;
    size_t len = 0;
    if (t.compare(i, 3, "NaN") == 0) {
      mark = kNanMark;
      len = 3;
    } else if (t.compare(i, 8, "Infinity") == 0) {
      mark = kInfMark;
      len = 8;
    } else if (t.compare(i, 9, "-Infinity") == 0) {
      mark = kNinfMark;
      len = 9;
    }
    if (mark == nullptr) {
      out->push_back(c);
      continue;
    }
    const std::string quoted = std::string("\"") + mark + "\"";
    out->append(quoted);
    added += quoted.size() - len;
    shifts->emplace_back(out->size(), added);
    i += len - 1;
    changed = true;
  }
  return changed;
}

// The offset in the original text of offset `pos` in the rewritten one.
size_t OriginalOffset(size_t pos, const std::vector<std::pair<size_t, size_t>>& shifts) {
  size_t added = 0;
  for (const auto& s : shifts) {
    if (s.first > pos) break;
    added = s.second;
  }
  return pos >= added ? pos - added : 0;
}

// Builds the JsonValue straight from nlohmann-json's SAX events (no tree of
// the library's own in between).
class Builder : public nlohmann::json_sax<nlohmann::json> {
 public:
  explicit Builder(JsonValue* root) : root_(root) {}

  bool null() override { return Add(JsonValue()); }
  bool boolean(bool v) override { return Add(JsonValue::Bool(v)); }
  bool number_integer(number_integer_t v) override { return Add(JsonValue::Number(double(v))); }
  bool number_unsigned(number_unsigned_t v) override { return Add(JsonValue::Number(double(v))); }
  bool number_float(number_float_t v, const string_t&) override {
    return Add(JsonValue::Number(v));
  }
  bool string(string_t& s) override {
    if (s == kNanMark) return Add(JsonValue::Number(std::numeric_limits<double>::quiet_NaN()));
    if (s == kInfMark) return Add(JsonValue::Number(std::numeric_limits<double>::infinity()));
    if (s == kNinfMark) return Add(JsonValue::Number(-std::numeric_limits<double>::infinity()));
    return Add(JsonValue::String(std::move(s)));
  }
  bool binary(binary_t&) override { return Add(JsonValue()); }
  bool start_object(std::size_t) override { return Open(JsonValue::kObject); }
  bool key(string_t& k) override {
    key_ = std::move(k);
    return true;
  }
  bool end_object() override { return Close(); }
  bool start_array(std::size_t) override { return Open(JsonValue::kArray); }
  bool end_array() override { return Close(); }
  bool parse_error(std::size_t, const std::string&,
                   const nlohmann::detail::exception& ex) override {
    // "[json.exception.parse_error.101] parse error at line 1, column 12:
    // syntax error while parsing ..." -> the description.
    error_ = ex.what();
    const size_t col = error_.find("column ");
    const size_t colon = col == std::string::npos ? std::string::npos : error_.find(": ", col);
    if (colon != std::string::npos) error_ = error_.substr(colon + 2);
    if (const auto* pe = dynamic_cast<const nlohmann::detail::parse_error*>(&ex)) {
      error_byte_ = pe->byte > 0 ? size_t(pe->byte - 1) : 0;
    }
    return false;
  }

  bool too_deep() const { return too_deep_; }
  const std::string& error() const { return error_; }
  size_t error_byte() const { return error_byte_; }

 private:
  // Adds `v` where the parser is (the root, an array, a member) and returns
  // where it went.
  JsonValue* Place(JsonValue v) {
    if (stack_.empty()) {
      *root_ = std::move(v);
      return root_;
    }
    JsonValue* top = stack_.back();
    if (top->is_array()) {
      top->mutable_array().push_back(std::move(v));
      return &top->mutable_array().back();
    }
    top->mutable_object().emplace_back(std::move(key_), std::move(v));
    key_.clear();
    return &top->mutable_object().back().second;
  }
  bool Add(JsonValue v) {
    Place(std::move(v));
    return true;
  }
  // The container stays where it is while open: only the innermost open one
  // grows, so the pointers on the stack stay valid.
  bool Open(JsonValue::Type t) {
    // The same bound as before the library: hostile nesting is refused.
    if (stack_.size() >= 64) {
      too_deep_ = true;
      return false;
    }
    JsonValue c;
    c.SetType(t);
    stack_.push_back(Place(std::move(c)));
    return true;
  }
  bool Close() {
    stack_.pop_back();
    return true;
  }

  JsonValue* root_;
  std::vector<JsonValue*> stack_;
  std::string key_;
  bool too_deep_ = false;
  std::string error_;
  size_t error_byte_ = 0;
};

}  // namespace

Status ParseJson(const std::string& text, JsonValue* out) {
  *out = JsonValue();
  std::string rewritten;
  std::vector<std::pair<size_t, size_t>> shifts;
  const bool changed =
      text.find_first_of("NI") != std::string::npos && Rewrite(text, &rewritten, &shifts);
  const std::string& t = changed ? rewritten : text;
  Builder b(out);
  if (nlohmann::json::sax_parse(t, &b)) return Status::Ok();
  *out = JsonValue();
  if (b.too_deep()) return Status::Corrupt("json: nesting too deep (more than 64 levels)");
  return Status::Corrupt(
      "json: " + b.error() + " at offset " +
      std::to_string(changed ? OriginalOffset(b.error_byte(), shifts) : b.error_byte()));
}

std::string JsonString(const std::string& s) {
  std::string o = "\"";
  for (unsigned char c : s) {
    switch (c) {
      case '"':
        o += "\\\"";
        break;
      case '\\':
        o += "\\\\";
        break;
      case '\n':
        o += "\\n";
        break;
      case '\r':
        o += "\\r";
        break;
      case '\t':
        o += "\\t";
        break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", c);
          o += buf;
        } else {
          o.push_back(char(c));
        }
    }
  }
  o += "\"";
  return o;
}

std::string JsonNumber(double v) {
  if (!std::isfinite(v)) return "null";
  // The shortest of 15 / 16 / 17 significant digits that reads back to the
  // same double: files round-trip exactly (resumed aggregates are equal).
  char buf[40];
  for (int digits = 15; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof(buf), "%.*g", digits, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

}  // namespace eval
}  // namespace navsafe
