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

Status FromNlohmann(const nlohmann::ordered_json& j, int depth, JsonValue* out) {
  // The same bound as before the library: hostile nesting is refused.
  if (depth > 64) return Status::Corrupt("json: nesting too deep");
  switch (j.type()) {
    case nlohmann::ordered_json::value_t::null:
    case nlohmann::ordered_json::value_t::discarded:
      *out = JsonValue();
      return Status::Ok();
    case nlohmann::ordered_json::value_t::boolean:
      *out = JsonValue::Bool(j.get<bool>());
      return Status::Ok();
    case nlohmann::ordered_json::value_t::number_integer:
    case nlohmann::ordered_json::value_t::number_unsigned:
    case nlohmann::ordered_json::value_t::number_float:
      *out = JsonValue::Number(j.get<double>());
      return Status::Ok();
    case nlohmann::ordered_json::value_t::string: {
      const std::string& s = j.get_ref<const std::string&>();
      if (s == kNanMark) {
        *out = JsonValue::Number(std::numeric_limits<double>::quiet_NaN());
      } else if (s == kInfMark) {
        *out = JsonValue::Number(std::numeric_limits<double>::infinity());
      } else if (s == kNinfMark) {
        *out = JsonValue::Number(-std::numeric_limits<double>::infinity());
      } else {
        *out = JsonValue::String(s);
      }
      return Status::Ok();
    }
    case nlohmann::ordered_json::value_t::array: {
      JsonValue a;
      a.SetType(JsonValue::kArray);
      a.mutable_array().resize(j.size());
      size_t k = 0;
      for (const auto& e : j)
        NAVSAFE_RETURN_IF_ERROR(FromNlohmann(e, depth + 1, &a.mutable_array()[k++]));
      *out = std::move(a);
      return Status::Ok();
    }
    case nlohmann::ordered_json::value_t::object: {
      JsonValue o;
      o.SetType(JsonValue::kObject);
      o.mutable_object().reserve(j.size());
      for (auto it = j.begin(); it != j.end(); ++it) {
        o.mutable_object().emplace_back(it.key(), JsonValue());
        NAVSAFE_RETURN_IF_ERROR(
            FromNlohmann(it.value(), depth + 1, &o.mutable_object().back().second));
      }
      *out = std::move(o);
      return Status::Ok();
    }
    case nlohmann::ordered_json::value_t::binary:
      break;
  }
  return Status::Corrupt("json: unsupported value");
}

}  // namespace

Status ParseJson(const std::string& text, JsonValue* out) {
  *out = JsonValue();
  std::string rewritten;
  std::vector<std::pair<size_t, size_t>> shifts;
  const bool changed =
      text.find_first_of("NI") != std::string::npos && Rewrite(text, &rewritten, &shifts);
  const std::string& t = changed ? rewritten : text;
  nlohmann::ordered_json j;
  try {
    j = nlohmann::ordered_json::parse(t);
  } catch (const nlohmann::ordered_json::parse_error& e) {
    // "[json.exception.parse_error.101] parse error at line 1, column 12:
    // syntax error while parsing ..." -> the description and the offset in
    // the caller's text.
    std::string what = e.what();
    const size_t col = what.find("column ");
    const size_t colon = col == std::string::npos ? std::string::npos : what.find(": ", col);
    if (colon != std::string::npos) what = what.substr(colon + 2);
    const size_t at = e.byte > 0 ? size_t(e.byte - 1) : 0;
    return Status::Corrupt("json: " + what + " at offset " +
                           std::to_string(changed ? OriginalOffset(at, shifts) : at));
  }
  return FromNlohmann(j, 0, out);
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
