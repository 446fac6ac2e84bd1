// Declared, typed parameters: what a controller can be configured with, listed and checked by name.
#pragma once

#include <limits>
#include <map>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

namespace offroad {

/// One declared parameter: a name, a type (number, integer, bool, string), its default and limits.
struct ParameterInfo {
  enum class Type { number, integer, boolean, string };
  std::string name;
  Type type = Type::number;
  std::string description;
  nlohmann::json default_value;
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  std::vector<std::string> choices;  ///< for strings: the allowed values (empty: any)
};

/// A set of declared parameters with current values.
///
/// Declare each parameter once with its default and range; `configure` then applies a JSON object,
/// rejecting unknown keys, wrong types and out-of-range values with an InputError that names the
/// parameter, the value and `context` (for example the controller or the config file).
class Parameters {
 public:
  Parameters& number(const std::string& name, double default_value, double min, double max,
                     const std::string& description);
  Parameters& integer(const std::string& name, long long default_value, long long min, long long max,
                      const std::string& description);
  Parameters& boolean(const std::string& name, bool default_value, const std::string& description);
  Parameters& string(const std::string& name, const std::string& default_value,
                     const std::vector<std::string>& choices, const std::string& description);

  /// Applies overrides from a JSON object. Throws InputError on any unknown or invalid entry.
  void configure(const nlohmann::json& overrides, const std::string& context);

  double get_number(const std::string& name) const;
  long long get_integer(const std::string& name) const;
  bool get_boolean(const std::string& name) const;
  std::string get_string(const std::string& name) const;

  const std::vector<ParameterInfo>& declared() const { return declared_; }
  /// Current values as a JSON object (what an episode record stores as the configuration).
  nlohmann::json values() const { return values_; }

 private:
  const ParameterInfo& info(const std::string& name) const;
  std::vector<ParameterInfo> declared_;
  nlohmann::json values_ = nlohmann::json::object();
};

/// One line per declared parameter: name, type, default, allowed values and description, in
/// columns (what `offroad list --controller NAME` prints).
std::string describe_parameters(const std::vector<ParameterInfo>& declared);

}  // namespace offroad
