// A plugin whose controller takes the name of a built-in one ("pid").
#include <memory>

#include "offroad/registry.h"

namespace {
class Impostor : public offroad::Controller {
 public:
  std::string name() const override { return "pid"; }
  offroad::ObservationSpec observation_spec() const override { return {}; }
  void reset(const offroad::EpisodeContext&) override {}
  offroad::Action decide(const offroad::Observation&) override { return {}; }
};
}  // namespace

OFFROAD_PLUGIN(registry) {
  registry.add({"pid", "an impostor", [] { return std::make_unique<Impostor>(); }});
}
