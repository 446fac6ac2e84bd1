#include "offroad/registry.h"

#include "offroad/error.h"

namespace offroad {

void ControllerRegistry::add(ControllerFactory factory) {
  if (factory.name.empty()) throw InputError(factory.origin + ": a controller needs a non-empty name");
  if (!factory.create) throw InputError(factory.origin + ": controller \"" + factory.name + "\" has no factory");
  for (const auto& f : factories_)
    if (f.name == factory.name)
      throw InputError(factory.origin + ": controller \"" + factory.name + "\" is already registered by " +
                       f.origin);
  factories_.push_back(std::move(factory));
}

bool ControllerRegistry::contains(const std::string& name) const {
  for (const auto& f : factories_)
    if (f.name == name) return true;
  return false;
}

const ControllerFactory& ControllerRegistry::factory(const std::string& name) const {
  for (const auto& f : factories_)
    if (f.name == name) return f;
  std::string known;
  for (const auto& f : factories_) known += (known.empty() ? "" : ", ") + f.name;
  throw InputError("unknown controller \"" + name + "\" (known: " + known + ")");
}

std::unique_ptr<Controller> ControllerRegistry::create(const std::string& name, const nlohmann::json& config) const {
  const ControllerFactory& f = factory(name);
  std::unique_ptr<Controller> controller = f.create();
  if (!controller) throw InputError(f.origin + ": factory of \"" + name + "\" returned no controller");
  controller->mutable_parameters().configure(config, "controller \"" + name + "\"");
  return controller;
}

}  // namespace offroad
