#include "offroad/parameters.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "offroad/error.h"

namespace offroad {

namespace {
std::string range_text(double lo, double hi) {
  std::ostringstream os;
  os << "[" << lo << ", " << hi << "]";
  return os.str();
}
}  // namespace

Parameters& Parameters::number(const std::string& name, double default_value, double min, double max,
                               const std::string& description) {
  OFFROAD_CHECK(!values_.contains(name), "parameter declared twice: " + name);
  declared_.push_back({name, ParameterInfo::Type::number, description, default_value, min, max, {}});
  values_[name] = default_value;
  return *this;
}

Parameters& Parameters::integer(const std::string& name, long long default_value, long long min, long long max,
                                const std::string& description) {
  OFFROAD_CHECK(!values_.contains(name), "parameter declared twice: " + name);
  declared_.push_back({name, ParameterInfo::Type::integer, description, default_value, static_cast<double>(min),
                       static_cast<double>(max), {}});
  values_[name] = default_value;
  return *this;
}

Parameters& Parameters::boolean(const std::string& name, bool default_value, const std::string& description) {
  OFFROAD_CHECK(!values_.contains(name), "parameter declared twice: " + name);
  declared_.push_back({name, ParameterInfo::Type::boolean, description, default_value, 0, 1, {}});
  values_[name] = default_value;
  return *this;
}

Parameters& Parameters::string(const std::string& name, const std::string& default_value,
                               const std::vector<std::string>& choices, const std::string& description) {
  OFFROAD_CHECK(!values_.contains(name), "parameter declared twice: " + name);
  declared_.push_back({name, ParameterInfo::Type::string, description, default_value, 0, 0, choices});
  values_[name] = default_value;
  return *this;
}

void Parameters::configure(const nlohmann::json& overrides, const std::string& context) {
  if (overrides.is_null()) return;
  if (!overrides.is_object()) throw InputError(context + ": parameters must be a JSON object");
  for (auto it = overrides.begin(); it != overrides.end(); ++it) {
    const std::string& key = it.key();
    const ParameterInfo* p = nullptr;
    for (const auto& d : declared_)
      if (d.name == key) p = &d;
    if (!p) {
      std::string known;
      for (const auto& d : declared_) known += (known.empty() ? "" : ", ") + d.name;
      throw InputError(context + ": unknown parameter \"" + key + "\" (known: " + (known.empty() ? "none" : known) + ")");
    }
    const auto& v = it.value();
    const std::string where = context + ": parameter \"" + key + "\"";
    switch (p->type) {
      case ParameterInfo::Type::number: {
        if (!v.is_number()) throw InputError(where + ": expected a number, got " + v.dump());
        const double x = v.get<double>();
        if (!std::isfinite(x) || x < p->min || x > p->max)
          throw InputError(where + ": value " + v.dump() + " out of range " + range_text(p->min, p->max));
        values_[key] = x;
        break;
      }
      case ParameterInfo::Type::integer: {
        if (!v.is_number_integer()) throw InputError(where + ": expected an integer, got " + v.dump());
        const double x = v.get<double>();
        if (x < p->min || x > p->max)
          throw InputError(where + ": value " + v.dump() + " out of range " + range_text(p->min, p->max));
        values_[key] = v.get<long long>();
        break;
      }
      case ParameterInfo::Type::boolean:
        if (!v.is_boolean()) throw InputError(where + ": expected true or false, got " + v.dump());
        values_[key] = v.get<bool>();
        break;
      case ParameterInfo::Type::string: {
        if (!v.is_string()) throw InputError(where + ": expected a string, got " + v.dump());
        const auto s = v.get<std::string>();
        if (!p->choices.empty()) {
          bool ok = false;
          std::string list;
          for (const auto& c : p->choices) {
            ok = ok || c == s;
            list += (list.empty() ? "" : ", ") + c;
          }
          if (!ok) throw InputError(where + ": \"" + s + "\" is not one of " + list);
        }
        values_[key] = s;
        break;
      }
    }
  }
}

const ParameterInfo& Parameters::info(const std::string& name) const {
  for (const auto& d : declared_)
    if (d.name == name) return d;
  OFFROAD_CHECK(false, "undeclared parameter read: " + name);
  return declared_.front();
}

double Parameters::get_number(const std::string& name) const {
  info(name);
  return values_.at(name).get<double>();
}
long long Parameters::get_integer(const std::string& name) const {
  info(name);
  return values_.at(name).get<long long>();
}
bool Parameters::get_boolean(const std::string& name) const {
  info(name);
  return values_.at(name).get<bool>();
}
std::string Parameters::get_string(const std::string& name) const {
  info(name);
  return values_.at(name).get<std::string>();
}

std::string describe_parameters(const std::vector<ParameterInfo>& declared) {
  static const char* const kTypes[] = {"number", "integer", "boolean", "string"};
  std::vector<std::vector<std::string>> rows;
  for (const auto& p : declared) {
    std::string allowed;
    switch (p.type) {
      case ParameterInfo::Type::number:
      case ParameterInfo::Type::integer:
        allowed = range_text(p.min, p.max);
        break;
      case ParameterInfo::Type::boolean:
        allowed = "true or false";
        break;
      case ParameterInfo::Type::string:
        for (const auto& c : p.choices) allowed += (allowed.empty() ? "one of " : ", ") + c;
        if (allowed.empty()) allowed = "any string";
        break;
    }
    rows.push_back({p.name, kTypes[static_cast<int>(p.type)], p.default_value.dump(), allowed, p.description});
  }
  std::vector<size_t> width(4, 0);
  for (const auto& row : rows)
    for (size_t c = 0; c < width.size(); ++c) width[c] = std::max(width[c], row[c].size());
  std::string out;
  for (const auto& row : rows) {
    std::string line = "  ";
    for (size_t c = 0; c < width.size(); ++c) line += row[c] + std::string(width[c] - row[c].size() + 2, ' ');
    out += line + row[4] + "\n";
  }
  return out;
}

}  // namespace offroad
