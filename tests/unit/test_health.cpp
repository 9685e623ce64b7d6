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

// The speed check after each step sees the free particles (whose speeds the fixed-step methods
// note as they write them, when no obstacle can touch the cloth) and the pinned ones (moving at
// their prescribed velocity), and measures the same speed with no obstacle, with one culled and
// with one whose bounds overlap the cloth's (the check's own pass), for every method.
TEST(Health, TheSpeedCheckSeesFreeAndPinnedParticlesWhateverTheObstacles) {
  enum class Fast { none, free, pinned };
  enum class Nearby { nothing, culled, overlapping };
  struct Outcome {
    bool diverged = false;
    std::string reason;
  };
  const auto run = [](Method method, Fast fast, Nearby nearby) {
    Simulation sim;
    const ClothId id = sim.add_cloth(scenes::hanging_cloth(12));
    Stepping stepping;
    stepping.method = method;
    sim.set_stepping(stepping);
    HealthLimits limits;
    limits.max_speed = 5.0;  // m/s
    sim.set_health_limits(limits);
    const Field3 x = sim.positions(id);
    const Vec3 top_corner = x.colwise().maxCoeff().transpose();
    if (nearby != Nearby::nothing) {
      // Beyond the cloth's top corner: its bounds overlap the cloth's box unless moved away, and
      // no particle comes within its radius.
      Obstacle sphere;
      sphere.radius = 0.25;
      sphere.center = top_corner + Vec3(0.2, 0.2, 0.0) + (nearby == Nearby::culled ? Vec3(0.0, 0.0, 5.0) : Vec3::Zero());
      sim.add_obstacle(sphere);
    }
    Field3 v = Field3::Zero(x.rows(), 3);
    if (fast == Fast::free) v.rowwise() = Eigen::RowVector3d(4.0, 0.0, 4.0).array();  // 5.66 m/s, the whole cloth
    sim.set_state(id, x, v);
    if (fast == Fast::pinned) {
      const int corner = sim.pins(id).front().particle;
      sim.pin(id, corner, x.row(corner).transpose(), Vec3(0.0, 0.0, 6.0));
    }
    sim.advance(1.0 / 60.0);
    const WorkCounters& counters = sim.counters();
    EXPECT_EQ(counters.obstacles_culled > 0, nearby == Nearby::culled);
    EXPECT_EQ(counters.collision_tests > 0, nearby == Nearby::overlapping);
    return Outcome{sim.health(id).diverged, sim.health(id).reason};
  };
  for (Method method : all_methods()) {
    for (Fast fast : {Fast::none, Fast::free, Fast::pinned}) {
      const Outcome alone = run(method, fast, Nearby::nothing);
      EXPECT_EQ(alone.diverged, fast != Fast::none) << method_name(method);
      if (fast != Fast::none) {
        EXPECT_EQ(alone.reason.rfind("speed ", 0), 0u) << alone.reason;
      }
      for (Nearby nearby : {Nearby::culled, Nearby::overlapping}) {
        const Outcome with = run(method, fast, nearby);
        EXPECT_EQ(with.diverged, alone.diverged) << method_name(method);
        EXPECT_EQ(with.reason, alone.reason) << method_name(method);
      }
    }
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
