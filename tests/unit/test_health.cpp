// Numerical health: divergence is detected, reported and recoverable; snapshots restore exactly.

#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "drape/core/scenes.hpp"
#include "test_support.hpp"

namespace drape {
namespace {

TEST(Health, NonFiniteStateIsReportedNotPropagated) {
  for (Method method : all_methods()) {
    Simulation sim;
    const ClothId id = sim.add_cloth(scenes::hanging_cloth(12));
    Stepping stepping;
    stepping.method = method;
    sim.set_stepping(stepping);
    sim.advance(1.0 / 60.0);
    Field3 v = sim.velocities(id);
    v(40, 1) = std::numeric_limits<double>::quiet_NaN();
    sim.set_state(id, sim.positions(id), v);
    const FrameReport report = sim.advance(1.0 / 60.0);
    ASSERT_EQ(report.diverged, std::vector<ClothId>{id}) << method_name(method);
    EXPECT_TRUE(sim.health(id).diverged);
    EXPECT_NE(sim.health(id).reason.find("non-finite"), std::string::npos) << sim.health(id).reason;
    const std::uint64_t steps = sim.counters().steps;
    sim.advance(1.0 / 60.0);
    EXPECT_EQ(sim.counters().steps, steps) << method_name(method);  // a diverged cloth is not stepped
    sim.restore_last_good(id);
    EXPECT_FALSE(sim.health(id).diverged);
    EXPECT_TRUE(sim.positions(id).allFinite() && sim.velocities(id).allFinite());
    sim.advance(1.0 / 60.0);
    EXPECT_FALSE(sim.health(id).diverged) << method_name(method);
    EXPECT_EQ(sim.health(id).divergence_count, 1);
  }
}

TEST(Health, RestoreLastGoodPutsMovingPinsBack) {
  Simulation sim;
  const ClothId id = sim.add_cloth(scenes::hanging_cloth(12));
  const int corner = sim.pins(id).front().particle;
  sim.pin(id, corner, sim.positions(id).row(corner).transpose(), Vec3(0.5, 0.0, 0.0));
  test::run_frames(sim, 5, 1.0 / 60.0);
  const Vec3 good_pin = sim.pins(id).front().position;
  const Field3 good_x = sim.positions(id);
  Field3 v = sim.velocities(id);
  v(40, 0) = std::numeric_limits<double>::infinity();
  sim.set_state(id, sim.positions(id), v);
  sim.advance(1.0 / 60.0);
  ASSERT_TRUE(sim.health(id).diverged);
  sim.restore_last_good(id);
  EXPECT_EQ(sim.pins(id).front().position, good_pin);
  EXPECT_TRUE((sim.positions(id) == good_x).all());
}

TEST(Health, TooLargeAStepIsCaught) {
  Simulation sim;
  const ClothId id = sim.add_cloth(scenes::hanging_cloth(16));
  Stepping stepping;
  stepping.dt = 3.0 * sim.stability(id).stable_dt;
  stepping.auto_dt = false;
  sim.set_stepping(stepping);
  bool caught = false;
  for (int f = 0; f < 60 && !caught; ++f) caught = !sim.advance(1.0 / 60.0).diverged.empty();
  EXPECT_TRUE(caught);
  EXPECT_FALSE(sim.health(id).reason.empty());
}

TEST(Health, SnapshotRestoreContinuesBitForBit) {
  // For every method, with a stretchy material (the strain-driven re-estimates of the stable
  // step must come back too) and a moving obstacle.
  for (Method method : all_methods()) {
    if (method == Method::explicit_euler) continue;  // unstable undamped out-of-plane modes
    Simulation sim;
    ClothSpec spec = scenes::hanging_cloth(12);
    spec.material = *material_preset("knit");
    sim.add_cloth(spec);
    Obstacle ball;
    ball.center = {0.0, 0.0, 0.1};
    ball.velocity = {0.0, 0.0, -0.5};
    sim.add_obstacle(ball);
    Stepping stepping;
    stepping.method = method;
    stepping.tolerance = 1e-5;
    sim.set_stepping(stepping);
    test::run_frames(sim, 10, 1.0 / 60.0);
    const auto snap = sim.snapshot();
    test::run_frames(sim, 20, 1.0 / 60.0);
    const std::uint64_t expected = test::state_hash(sim);
    const double time = sim.time();
    sim.restore(*snap);
    test::run_frames(sim, 20, 1.0 / 60.0);
    EXPECT_EQ(test::state_hash(sim), expected) << method_name(method);
    EXPECT_DOUBLE_EQ(sim.time(), time);
  }
}

}  // namespace
}  // namespace drape
