// Numerical health: divergence is detected, reported and recoverable; snapshots restore exactly.

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <string>
#include <vector>

#include "drape/core/scenes.hpp"
#include "test_support.hpp"
#include "thread_pool.hpp"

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

// The speed check after each step sees every free particle (whose speeds the fixed-step
// methods note as they write each row, when no obstacle can touch the cloth) and every pinned
// one (moving at its prescribed velocity), on two threads (two bands of rows), and measures the
// same with no obstacle, with one culled and with one whose bounds overlap the cloth's (the
// check's own pass after the contacts), for every method.
TEST(Health, TheSpeedCheckSeesEveryParticleWhateverTheObstacles) {
  constexpr int kN = 12;
  constexpr double kLimit = 5.0;  // m/s
  enum class Nearby { nothing, culled, overlapping };
  struct Outcome {
    bool diverged = false;
    std::string reason;
    std::uint64_t steps = 0;  // taken until the check caught it
  };
  // `fast`: the particle made fast (-1: none), with velocity u; pinned particles keep their pin
  // and get u as their prescribed velocity.
  const auto run = [](Method method, int fast, const Vec3& u, Nearby nearby, bool undamped) {
    ThreadPool pool(2);
    Simulation sim;
    // Undamped, with symplectic Euler (which reads only positions), a pin's velocity reaches no
    // other particle within the step whose check must catch it.
    ClothSpec spec = scenes::hanging_cloth(kN);
    if (undamped) {
      spec.material.structural.damping = spec.material.shear.damping = spec.material.flex.damping = 0.0;
      spec.forces.damping = 0.0;
    }
    const ClothId id = sim.add_cloth(spec);
    sim.set_executor(&pool, 0);
    Stepping stepping;
    stepping.method = method;
    // Steps of dt for the implicit methods: their error control would first halve the step the
    // fast particle makes inaccurate, down to 1/16 of it, each part a step before the check.
    stepping.auto_dt = !is_implicit(method);
    sim.set_stepping(stepping);
    HealthLimits limits;
    limits.max_speed = kLimit;
    sim.set_health_limits(limits);
    const Field3 x = sim.positions(id);
    if (nearby != Nearby::nothing) {
      // Beyond the cloth's top corner: its bounds overlap the cloth's box unless moved away, and
      // no particle comes within its radius.
      Obstacle sphere;
      sphere.radius = 0.25;
      const Vec3 top_corner = x.colwise().maxCoeff().transpose().matrix();
      sphere.center = top_corner + Vec3(0.2, 0.2, 0.0) + (nearby == Nearby::culled ? Vec3(0.0, 0.0, 5.0) : Vec3::Zero());
      sim.add_obstacle(sphere);
    }
    const std::vector<Pin> pins = sim.pins(id);
    const auto pin = std::find_if(pins.begin(), pins.end(), [&](const Pin& p) { return p.particle == fast; });
    if (pin != pins.end()) {
      sim.pin(id, fast, pin->position, u);
    } else if (fast >= 0) {
      Field3 v = Field3::Zero(x.rows(), 3);
      v.row(fast) = u.transpose().array();
      sim.set_state(id, x, v);
    }
    sim.advance(1.0 / 60.0);
    const WorkCounters& counters = sim.counters();
    // Which pass ran, unless non-finite positions left the cloth without bounds (or dopri5
    // refused the non-finite step before any check).
    if (counters.steps > 0 && sim.positions(id).allFinite()) {
      EXPECT_EQ(counters.obstacles_culled > 0, nearby == Nearby::culled);
      EXPECT_EQ(counters.collision_tests > 0, nearby == Nearby::overlapping);
    }
    return Outcome{sim.health(id).diverged, sim.health(id).reason, counters.steps};
  };
  const auto check = [&](Method method, int fast, const Vec3& u, const char* expected, bool undamped = false) {
    const Outcome alone = run(method, fast, u, Nearby::nothing, undamped);
    EXPECT_EQ(alone.diverged, expected != nullptr) << method_name(method) << " particle " << fast;
    if (expected != nullptr) {
      EXPECT_EQ(alone.reason.rfind(expected, 0), 0u) << method_name(method) << " particle " << fast << ": " << alone.reason;
      EXPECT_LE(alone.steps, 1u) << method_name(method) << " particle " << fast;  // caught by the first step's check
    }
    for (Nearby nearby : {Nearby::culled, Nearby::overlapping}) {
      const Outcome with = run(method, fast, u, nearby, undamped);
      EXPECT_EQ(with.diverged, alone.diverged) << method_name(method) << " particle " << fast;
      EXPECT_EQ(with.reason, alone.reason) << method_name(method) << " particle " << fast;
    }
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (Method method : all_methods()) {
    check(method, -1, Vec3::Zero(), nullptr);
    // One fast free particle in each row, both bands and the rows by their boundary among them:
    // 100 m/s, far above the limit after any one step.
    for (int j = 0; j < kN; ++j) check(method, j * kN + kN / 2, Vec3(60.0, 0.0, 80.0), "speed ");
    const std::vector<Pin> pins = [] {
      Simulation sim;
      return sim.pins(sim.add_cloth(scenes::hanging_cloth(kN)));
    }();
    ASSERT_FALSE(pins.empty());
    for (const Pin& pin : pins) {
      check(method, pin.particle, Vec3(0.0, 0.0, 6.0), "speed ");
      check(method, pin.particle, Vec3(0.0, nan, 0.0), "non-finite", true);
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
