// JSON for the evaluator's files (result JSON, persisted episode lines, the
// agent's JSON-lines training log): a value type read by nlohmann-json, and
// writer helpers for the files whose exact bytes are pinned (result.json,
// episode lines). The reader is tolerant where Python's json module is: it
// accepts NaN, Infinity and -Infinity as numbers. Value types; thread-safe as
// values.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "navsafe/common/status.h"

namespace navsafe {
namespace eval {

class JsonValue {
 public:
  enum Type { kNull = 0, kBool, kNumber, kString, kArray, kObject };

  JsonValue() = default;
  static JsonValue Number(double v);
  static JsonValue String(std::string v);
  static JsonValue Bool(bool v);

  Type type() const { return type_; }
  bool is_null() const { return type_ == kNull; }
  bool is_number() const { return type_ == kNumber; }
  bool is_string() const { return type_ == kString; }
  bool is_object() const { return type_ == kObject; }
  bool is_array() const { return type_ == kArray; }

  double number() const { return number_; }
  bool boolean() const { return bool_; }
  const std::string& str() const { return string_; }
  const std::vector<JsonValue>& array() const { return array_; }
  std::vector<JsonValue>& mutable_array() { return array_; }
  const std::vector<std::pair<std::string, JsonValue>>& object() const { return object_; }
  std::vector<std::pair<std::string, JsonValue>>& mutable_object() { return object_; }

  // Member lookup (objects only); nullptr when absent or not an object.
  const JsonValue* Find(const std::string& key) const;
  // Convenience: the member as a number / string / bool, else `def`. null and
  // non-numbers give `def` for numbers.
  double NumberOr(const std::string& key, double def) const;
  std::string StringOr(const std::string& key, const std::string& def) const;
  bool BoolOr(const std::string& key, bool def) const;

  void SetType(Type t) { type_ = t; }

 private:
  Type type_ = kNull;
  double number_ = 0.0;
  bool bool_ = false;
  std::string string_;
  std::vector<JsonValue> array_;
  std::vector<std::pair<std::string, JsonValue>> object_;
};

// Parses one JSON document (nlohmann-json). Errors name the byte offset and
// what was expected; nesting deeper than 64 is refused.
Status ParseJson(const std::string& text, JsonValue* out);

// Writer helpers. JsonString quotes and escapes; JsonNumber writes a finite
// value with the fewest digits (15..17) that read back exactly, NaN/inf as
// null.
std::string JsonString(const std::string& s);
std::string JsonNumber(double v);

}  // namespace eval
}  // namespace navsafe
