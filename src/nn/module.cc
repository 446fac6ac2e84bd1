#include "nn/module.h"

namespace offroad::nn {

std::vector<NamedParameter> Module::parameters() {
  std::vector<NamedParameter> out;
  visit_parameters("", [&](const std::string& name, Parameter& p) { out.push_back({name, &p}); });
  return out;
}

std::vector<ConstNamedParameter> Module::parameters() const {
  // Visiting does not modify anything; the non-const visitor is shared so each module lists its
  // parameters in one place.
  std::vector<ConstNamedParameter> out;
  const_cast<Module*>(this)->visit_parameters(
      "", [&](const std::string& name, Parameter& p) { out.push_back({name, &p}); });
  return out;
}

std::vector<Parameter*> Module::parameter_storage() {
  std::vector<Parameter*> out;
  visit_parameters("", [&](const std::string&, Parameter& p) { out.push_back(&p); });
  return out;
}

void Module::zero_grad() {
  visit_parameters("", [](const std::string&, Parameter& p) { p.grad.setZero(); });
}

long Module::parameter_count() const {
  long n = 0;
  for (const auto& p : parameters()) n += p.parameter->value.size();
  return n;
}

}  // namespace offroad::nn
