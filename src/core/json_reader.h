// The one JSON reader: every file the project reads goes through it, so every error names the file
// and the field (e.g. "scenarios/hybrid.json: routes[3].goal.x: expected a number, got \"abc\"").
#pragma once

#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace offroad {

/// A view of one value in a JSON document, with its location for error messages.
class JsonField {
 public:
  JsonField(const nlohmann::json& value, std::string file, std::string path);

  /// A required member of an object. Throws InputError if this is not an object or the key is missing.
  JsonField operator[](std::string_view key) const;
  /// An optional member (nullopt if absent).
  std::optional<JsonField> find(std::string_view key) const;
  bool has(std::string_view key) const;
  /// An element of an array.
  JsonField at(size_t index) const;
  /// Number of array elements (throws if not an array).
  size_t size() const;
  /// Throws if this object has keys outside `allowed`.
  void expect_only(const std::vector<std::string>& allowed) const;

  double number(double min = -std::numeric_limits<double>::infinity(),
                double max = std::numeric_limits<double>::infinity()) const;
  long long integer(long long min = std::numeric_limits<long long>::min(),
                    long long max = std::numeric_limits<long long>::max()) const;
  unsigned long long unsigned_integer() const;
  bool boolean() const;
  std::string string() const;

  /// Member with a default when absent.
  double number_or(std::string_view key, double fallback,
                   double min = -std::numeric_limits<double>::infinity(),
                   double max = std::numeric_limits<double>::infinity()) const;
  long long integer_or(std::string_view key, long long fallback,
                       long long min = std::numeric_limits<long long>::min(),
                       long long max = std::numeric_limits<long long>::max()) const;
  bool boolean_or(std::string_view key, bool fallback) const;
  std::string string_or(std::string_view key, const std::string& fallback) const;

  bool is_object() const { return value_->is_object(); }
  bool is_array() const { return value_->is_array(); }
  const nlohmann::json& raw() const { return *value_; }
  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }

  /// Throws InputError "<file>: <path>: <message>".
  [[noreturn]] void fail(const std::string& message) const;

 private:
  const nlohmann::json* value_;
  std::string file_;
  std::string path_;
};

/// A parsed JSON file. Throws InputError naming the file on a missing file, a syntax error, nesting
/// deeper than 256 levels (which recursive copies and dumps of the value could not survive) or a key
/// repeated within one object (naming the key, the object's path and both lines).
class JsonDocument {
 public:
  static JsonDocument load(const std::filesystem::path& file);
  static JsonDocument parse(const std::string& text, const std::string& name);
  JsonField root() const { return JsonField(json_, name_, ""); }
  const nlohmann::json& json() const { return json_; }

 private:
  nlohmann::json json_;
  std::string name_;
};

}  // namespace offroad
