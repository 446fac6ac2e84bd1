// Controller configurations (--config JSON, EvalConfig::controller_config) applied to every
// registered controller's declared parameters.
#include "fuzz_target.h"

#include <cmath>
#include <stdexcept>
#include <utility>
#include <vector>

#include "core/json_reader.h"
#include "offroad/error.h"
#include "offroad/registry.h"

namespace offroad::fuzz::controller_config {

namespace {
// One default-constructed parameter set per registered controller, made once: creating planners
// for every input would measure their constructors, not the configuration reader.
const std::vector<std::pair<std::string, Parameters>>& defaults() {
  static const std::vector<std::pair<std::string, Parameters>> all = [] {
    std::vector<std::pair<std::string, Parameters>> out;
    for (const ControllerFactory& f : default_registry().factories())
      out.emplace_back(f.name, default_registry().create(f.name)->parameters());
    return out;
  }();
  return all;
}

// Every accepted value must be readable with its declared type and lie in its declared range.
void check(const std::string& controller, const Parameters& p) {
  for (const ParameterInfo& info : p.declared()) {
    const std::string where = controller + "." + info.name;
    switch (info.type) {
      case ParameterInfo::Type::number: {
        const double v = p.get_number(info.name);
        if (!std::isfinite(v) || v < info.min || v > info.max) throw std::logic_error(where + ": accepted out of range");
        break;
      }
      case ParameterInfo::Type::integer: {
        const long long v = p.get_integer(info.name);
        if (static_cast<double>(v) < info.min || static_cast<double>(v) > info.max)
          throw std::logic_error(where + ": accepted out of range");
        break;
      }
      case ParameterInfo::Type::boolean:
        p.get_boolean(info.name);
        break;
      case ParameterInfo::Type::string: {
        const std::string v = p.get_string(info.name);
        bool listed = info.choices.empty();
        for (const auto& c : info.choices) listed = listed || c == v;
        if (!listed) throw std::logic_error(where + ": accepted \"" + v + "\", not one of its choices");
        break;
      }
    }
  }
}
}  // namespace

int fuzz_one(const uint8_t* data, size_t size) {
  std::optional<JsonDocument> doc;
  try {
    doc = JsonDocument::parse(text_of(data, size), "fuzz-config.json");
  } catch (const InputError&) {
    return 0;
  }
  for (const auto& [name, declared] : defaults()) {
    Parameters p = declared;
    try {
      p.configure(doc->json(), "controller \"" + name + "\"");
    } catch (const InputError&) {
      continue;
    }
    check(name, p);
  }
  return 0;
}

}  // namespace offroad::fuzz::controller_config

OFFROAD_FUZZ_ENTRY(controller_config)
