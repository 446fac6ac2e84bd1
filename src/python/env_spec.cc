#include "python/env_spec.h"

#include <algorithm>

#include "offroad/error.h"
#include "scenario/suite.h"

namespace offroad::python {

std::shared_ptr<const std::vector<learning::DrivingRoute>> env_routes(const std::string& suite_name,
                                                                       const std::string& route) {
  const Suite suite = load_suite(suite_name);
  std::vector<learning::DrivingRoute> all = learning::routes_from_suite(suite);
  if (route.empty()) return std::make_shared<const std::vector<learning::DrivingRoute>>(std::move(all));
  for (auto& r : all)
    if (r.route.id == route) return std::make_shared<const std::vector<learning::DrivingRoute>>(1, std::move(r));
  if (!route.empty() && std::all_of(route.begin(), route.end(), [](char c) { return c >= '0' && c <= '9'; }) &&
      route.size() < 9) {
    const size_t index = std::stoul(route);
    if (index < all.size())
      return std::make_shared<const std::vector<learning::DrivingRoute>>(1, std::move(all[index]));
  }
  std::string ids;
  for (const auto& r : all) ids += (ids.empty() ? "" : ", ") + r.route.id;
  throw InputError("route \"" + route + "\": suite \"" + suite.name + "\" has no such route (ids: " + ids +
                   "; or an index 0.." + std::to_string(all.size() - 1) + ")");
}

}  // namespace offroad::python
