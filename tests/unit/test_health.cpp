// Numerical health: divergence is detected, reported and recoverable; snapshots restore exactly.

#include <gtest/gtest.h>

#include <limits>

#include "drape/core/scenes.hpp"
#include "test_support.hpp"

namespace drape {
namespace {

TEST(Health, NonFiniteStateIsReportedNotPropagated) {
  Simulation sim;
  const ClothId id = sim.add_cloth(scenes::hanging_cloth(12));
  sim.advance(1.0 / 60.0);
  Field3 v = sim.velocities(id);
  v(40, 1) = std::numeric_limits<double>::quiet_NaN();
  sim.set_state(id, sim.positions(id), v);
  const FrameReport report = sim.advance(1.0 / 60.0);
  ASSERT_EQ(report.diverged, std::vector<ClothId>{id});
  EXPECT_TRUE(sim.health(id).diverged);
  EXPECT_EQ(sim.health(id).reason, "non-finite velocity");
  const std::uint64_t steps = sim.counters().steps;
  sim.advance(1.0 / 60.0);
  EXPECT_EQ(sim.counters().steps, steps);  // a diverged cloth is not stepped
  sim.restore_last_good(id);
  EXPECT_FALSE(sim.health(id).diverged);
  EXPECT_TRUE(sim.positions(id).allFinite() && sim.velocities(id).allFinite());
  sim.advance(1.0 / 60.0);
  EXPECT_FALSE(sim.health(id).diverged);
  EXPECT_EQ(sim.health(id).divergence_count, 1);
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
  EXPECT_TRUE(sim.positions(id).allFinite() || sim.health(id).diverged);
}

TEST(Health, SnapshotRestoreContinuesBitForBit) {
  Simulation sim;
  sim.add_cloth(scenes::hanging_cloth(12));
  Obstacle ball;
  ball.center = {0.0, 0.0, 0.1};
  ball.velocity = {0.0, 0.0, -0.5};
  sim.add_obstacle(ball);
  test::run_frames(sim, 10, 1.0 / 60.0);
  const auto snap = sim.snapshot();
  test::run_frames(sim, 20, 1.0 / 60.0);
  const std::uint64_t expected = test::state_hash(sim);
  const double time = sim.time();
  sim.restore(*snap);
  test::run_frames(sim, 20, 1.0 / 60.0);
  EXPECT_EQ(test::state_hash(sim), expected);
  EXPECT_DOUBLE_EQ(sim.time(), time);
}

}  // namespace
}  // namespace drape
