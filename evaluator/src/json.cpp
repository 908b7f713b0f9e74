#include "navsafe/evaluator/json.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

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

// Recursive-descent parser over a string; depth-limited so hostile input
// cannot overflow the stack.
class Parser {
 public:
  explicit Parser(const std::string& t) : t_(t) {}

  Status Parse(JsonValue* out) {
    NAVSAFE_RETURN_IF_ERROR(Value(out, 0));
    Ws();
    if (i_ != t_.size()) return Err("trailing characters");
    return Status::Ok();
  }

 private:
  Status Err(const std::string& what) const {
    return Status::Corrupt("json: " + what + " at offset " + std::to_string(i_));
  }
  void Ws() {
    while (i_ < t_.size() && (t_[i_] == ' ' || t_[i_] == '\t' || t_[i_] == '\n' || t_[i_] == '\r'))
      ++i_;
  }
  bool Lit(const char* s) {
    size_t n = 0;
    while (s[n]) ++n;
    if (t_.compare(i_, n, s) == 0) {
      i_ += n;
      return true;
    }
    return false;
  }

  Status Value(JsonValue* out, int depth) {
    if (depth > 64) return Err("nesting too deep");
    Ws();
    if (i_ >= t_.size()) return Err("unexpected end");
    const char c = t_[i_];
    if (c == '{') return Object(out, depth);
    if (c == '[') return Array(out, depth);
    if (c == '"') {
      std::string s;
      NAVSAFE_RETURN_IF_ERROR(Str(&s));
      *out = JsonValue::String(std::move(s));
      return Status::Ok();
    }
    if (Lit("true")) {
      *out = JsonValue::Bool(true);
      return Status::Ok();
    }
    if (Lit("false")) {
      *out = JsonValue::Bool(false);
      return Status::Ok();
    }
    if (Lit("null")) {
      *out = JsonValue();
      return Status::Ok();
    }
    if (Lit("NaN")) {
      *out = JsonValue::Number(std::numeric_limits<double>::quiet_NaN());
      return Status::Ok();
    }
    if (Lit("Infinity")) {
      *out = JsonValue::Number(std::numeric_limits<double>::infinity());
      return Status::Ok();
    }
    if (Lit("-Infinity")) {
      *out = JsonValue::Number(-std::numeric_limits<double>::infinity());
      return Status::Ok();
    }
    if (c == '-' || (c >= '0' && c <= '9')) return Num(out);
    return Err(std::string("unexpected character '") + c + "'");
  }

  Status Num(JsonValue* out) {
    const size_t start = i_;
    if (t_[i_] == '-') ++i_;
    while (i_ < t_.size() && ((t_[i_] >= '0' && t_[i_] <= '9') || t_[i_] == '.' || t_[i_] == 'e' ||
                              t_[i_] == 'E' || t_[i_] == '+' || t_[i_] == '-'))
      ++i_;
    const std::string s = t_.substr(start, i_ - start);
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (end != s.c_str() + s.size() || s == "-") {
      i_ = start;
      return Err("bad number '" + s + "'");
    }
    *out = JsonValue::Number(v);
    return Status::Ok();
  }

  static void Utf8(uint32_t cp, std::string* s) {
    if (cp < 0x80) {
      s->push_back(char(cp));
    } else if (cp < 0x800) {
      s->push_back(char(0xC0 | (cp >> 6)));
      s->push_back(char(0x80 | (cp & 0x3F)));
    } else if (cp < 0x10000) {
      s->push_back(char(0xE0 | (cp >> 12)));
      s->push_back(char(0x80 | ((cp >> 6) & 0x3F)));
      s->push_back(char(0x80 | (cp & 0x3F)));
    } else {
      s->push_back(char(0xF0 | (cp >> 18)));
      s->push_back(char(0x80 | ((cp >> 12) & 0x3F)));
      s->push_back(char(0x80 | ((cp >> 6) & 0x3F)));
      s->push_back(char(0x80 | (cp & 0x3F)));
    }
  }

  Status Hex4(uint32_t* cp) {
    if (i_ + 4 > t_.size()) return Err("truncated \\u escape");
    uint32_t v = 0;
    for (int k = 0; k < 4; ++k) {
      const char h = t_[i_++];
      v <<= 4;
      if (h >= '0' && h <= '9')
        v |= uint32_t(h - '0');
      else if (h >= 'a' && h <= 'f')
        v |= uint32_t(h - 'a' + 10);
      else if (h >= 'A' && h <= 'F')
        v |= uint32_t(h - 'A' + 10);
      else
        return Err("bad \\u escape");
    }
    *cp = v;
    return Status::Ok();
  }

  Status Str(std::string* s) {
    ++i_;  // opening quote
    while (i_ < t_.size()) {
      const char c = t_[i_++];
      if (c == '"') return Status::Ok();
      if (c != '\\') {
        s->push_back(c);
        continue;
      }
      if (i_ >= t_.size()) break;
      const char e = t_[i_++];
      switch (e) {
        case '"':
          s->push_back('"');
          break;
        case '\\':
          s->push_back('\\');
          break;
        case '/':
          s->push_back('/');
          break;
        case 'b':
          s->push_back('\b');
          break;
        case 'f':
          s->push_back('\f');
          break;
        case 'n':
          s->push_back('\n');
          break;
        case 'r':
          s->push_back('\r');
          break;
        case 't':
          s->push_back('\t');
          break;
        case 'u': {
          uint32_t cp = 0;
          NAVSAFE_RETURN_IF_ERROR(Hex4(&cp));
          if (cp >= 0xD800 && cp < 0xDC00 && i_ + 6 <= t_.size() && t_[i_] == '\\' &&
              t_[i_ + 1] == 'u') {
            i_ += 2;
            uint32_t lo = 0;
            NAVSAFE_RETURN_IF_ERROR(Hex4(&lo));
            cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
          }
          Utf8(cp, s);
          break;
        }
        default:
          return Err("bad escape");
      }
    }
    return Err("unterminated string");
  }

  Status Array(JsonValue* out, int depth) {
    ++i_;
    out->SetType(JsonValue::kArray);
    Ws();
    if (i_ < t_.size() && t_[i_] == ']') {
      ++i_;
      return Status::Ok();
    }
    while (true) {
      JsonValue v;
      NAVSAFE_RETURN_IF_ERROR(Value(&v, depth + 1));
      out->mutable_array().push_back(std::move(v));
      Ws();
      if (i_ >= t_.size()) return Err("unterminated array");
      if (t_[i_] == ',') {
        ++i_;
        continue;
      }
      if (t_[i_] == ']') {
        ++i_;
        return Status::Ok();
      }
      return Err("expected ',' or ']'");
    }
  }

  Status Object(JsonValue* out, int depth) {
    ++i_;
    out->SetType(JsonValue::kObject);
    Ws();
    if (i_ < t_.size() && t_[i_] == '}') {
      ++i_;
      return Status::Ok();
    }
    while (true) {
      Ws();
      if (i_ >= t_.size() || t_[i_] != '"') return Err("expected a member name");
      std::string key;
      NAVSAFE_RETURN_IF_ERROR(Str(&key));
      Ws();
      if (i_ >= t_.size() || t_[i_] != ':') return Err("expected ':'");
      ++i_;
      JsonValue v;
      NAVSAFE_RETURN_IF_ERROR(Value(&v, depth + 1));
      out->mutable_object().emplace_back(std::move(key), std::move(v));
      Ws();
      if (i_ >= t_.size()) return Err("unterminated object");
      if (t_[i_] == ',') {
        ++i_;
        continue;
      }
      if (t_[i_] == '}') {
        ++i_;
        return Status::Ok();
      }
      return Err("expected ',' or '}'");
    }
  }

  const std::string& t_;
  size_t i_ = 0;
};

}  // namespace

Status ParseJson(const std::string& text, JsonValue* out) {
  *out = JsonValue();
  return Parser(text).Parse(out);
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
