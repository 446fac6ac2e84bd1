// The action contract of Controller::act (offroad/controller.h) and the parameter accessors a
// controller author has.
#include "offroad/controller.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace offroad {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Decides whatever it is told to, and counts its decisions.
class Scripted : public Controller {
 public:
  Scripted() { mutable_parameters().number("gain", 0.5, 0.0, 2.0, "throttle per unit of speed error"); }
  std::string name() const override { return "scripted"; }
  ObservationSpec observation_spec() const override { return {}; }
  void reset(const EpisodeContext&) override {}
  Action next;
  int decisions = 0;

 protected:
  Action decide(const Observation&) override {
    ++decisions;
    return {next.steer, next.throttle * parameters().get_number("gain") / 0.5};
  }
};

TEST(ActionContract, ActionsInRangePassUnchanged) {
  Scripted c;
  for (Action a : {Action{0.0, 0.0}, Action{-1.0, 1.0}, Action{0.3125, -0.999}}) {
    c.next = a;
    const Action out = c.act(Observation{});
    EXPECT_EQ(out.steer, a.steer);
    EXPECT_EQ(out.throttle, a.throttle);
  }
  EXPECT_EQ(c.decisions, 3);
}

TEST(ActionContract, EachComponentOutsideTheRangeIsClamped) {
  Scripted c;
  c.next = {2.5, -7.0};
  Action out = c.act(Observation{});
  EXPECT_EQ(out.steer, 1.0);
  EXPECT_EQ(out.throttle, -1.0);
  c.next = {-1.0000001, 0.25};
  out = c.act(Observation{});
  EXPECT_EQ(out.steer, -1.0);
  EXPECT_EQ(out.throttle, 0.25);
}

TEST(ActionContract, ANonFiniteComponentThrowsNonFiniteActionNamingBoth) {
  Scripted c;
  for (Action bad : {Action{kNaN, 0.0}, Action{0.0, kNaN}, Action{kInf, 0.5}, Action{0.5, -kInf}}) {
    c.next = bad;
    try {
      c.act(Observation{});
      ADD_FAILURE() << "no throw for steer " << bad.steer << ", throttle " << bad.throttle;
    } catch (const NonFiniteAction& e) {
      EXPECT_EQ(std::string(e.what()), "non-finite action (steer " + std::to_string(bad.steer) + ", throttle " +
                                           std::to_string(bad.throttle) + ")");
    }
  }
}

TEST(ActionContract, ClampActionLeavesANaNForItsCallerToJudge) {
  const Action a = clamp_action({kNaN, 4.0});
  EXPECT_TRUE(std::isnan(a.steer));
  EXPECT_EQ(a.throttle, 1.0);
  EXPECT_EQ(clamp_action({-kInf, 0.5}).steer, -1.0);
}

TEST(ControllerParameters, DeclaredInTheConstructorAndConfiguredThroughTheMutableAccessor) {
  Scripted c;
  EXPECT_EQ(c.parameters().get_number("gain"), 0.5);
  c.mutable_parameters().configure({{"gain", 1.0}}, "controller \"scripted\"");
  EXPECT_EQ(c.parameters().get_number("gain"), 1.0);
  c.next = {0.0, 0.4};
  EXPECT_DOUBLE_EQ(c.act(Observation{}).throttle, 0.8);
}

}  // namespace
}  // namespace offroad
