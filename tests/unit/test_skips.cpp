// Each skip of work a scene does not need is really skipped, and changes nothing it must not.

#include <gtest/gtest.h>

#include "drape/core/scenes.hpp"
#include "test_support.hpp"

namespace drape {
namespace {

Simulation& configure(Simulation& sim, Method method = Method::rk4) {
  Stepping stepping;
  stepping.method = method;
  stepping.dt = 4e-4;
  sim.set_stepping(stepping);
  sim.set_sleep(SleepSettings{false});
  return sim;
}

TEST(Skips, NoWindMeansNoWindPass) {
  Simulation calm;
  configure(calm).add_cloth(scenes::hanging_cloth(16));
  test::run_frames(calm, 5, 1.0 / 60.0);
  EXPECT_GT(calm.counters().force_evaluations, 0u);
  EXPECT_EQ(calm.counters().wind_evaluations, 0u);

  Simulation windy;
  ClothSpec spec = scenes::hanging_cloth(16);
  spec.forces.wind = {WindModel::aerodynamic, {0, 0, 3}, 0.5};
  configure(windy).add_cloth(spec);
  test::run_frames(windy, 5, 1.0 / 60.0);
  EXPECT_EQ(windy.counters().wind_evaluations, windy.counters().force_evaluations);

  // A wind model with zero coefficient is no wind at all, to the last bit.
  Simulation zero;
  spec.forces.wind.coefficient = 0.0;
  configure(zero).add_cloth(spec);
  test::run_frames(zero, 5, 1.0 / 60.0);
  EXPECT_EQ(zero.counters().wind_evaluations, 0u);
  EXPECT_EQ(test::state_hash(zero), test::state_hash(calm));
}

TEST(Skips, NoObstaclesMeansNoCollisionPass) {
  Simulation sim;
  configure(sim).add_cloth(scenes::hanging_cloth(16));
  test::run_frames(sim, 5, 1.0 / 60.0);
  EXPECT_EQ(sim.counters().collision_tests, 0u);
  EXPECT_EQ(sim.counters().obstacles_culled, 0u);
}

TEST(Skips, FarObstaclesAreCulledByBoundingBoxes) {
  Simulation plain;
  configure(plain).add_cloth(scenes::hanging_cloth(16));
  test::run_frames(plain, 5, 1.0 / 60.0);

  Simulation far;
  configure(far).add_cloth(scenes::hanging_cloth(16));
  Obstacle ball;
  ball.center = {5.0, 0.0, 0.0};
  far.add_obstacle(ball);
  Obstacle floor;
  floor.shape = ObstacleShape::plane;
  floor.center = {0.0, -3.0, 0.0};
  far.add_obstacle(floor);
  test::run_frames(far, 5, 1.0 / 60.0);
  EXPECT_EQ(far.counters().collision_tests, 0u);
  EXPECT_EQ(far.counters().obstacles_culled, 2 * far.counters().steps);
  EXPECT_EQ(test::state_hash(far), test::state_hash(plain));

  // The same ball under the cloth is tested against every free particle each step.
  Simulation near;
  const ClothId id = configure(near).add_cloth(scenes::hanging_cloth(16));
  ball.center = {0.0, 1.0, 0.2};  // its bounds reach the cloth's plane z = 0
  near.add_obstacle(ball);
  test::run_frames(near, 5, 1.0 / 60.0);
  EXPECT_EQ(near.counters().collision_tests, near.counters().steps * (256u - near.pins(id).size()));
}

TEST(Skips, PinnedParticlesAreNotIntegrated) {
  for (Method method : {Method::rk4, Method::symplectic_euler, Method::velocity_verlet, Method::dopri5}) {
    Simulation sim;
    ClothSpec spec = scenes::hanging_cloth(16);
    spec.pins = PinPreset::top_edge;
    const ClothId id = configure(sim, method).add_cloth(spec);
    test::run_frames(sim, 5, 1.0 / 60.0);
    const std::uint64_t steps = sim.counters().steps;
    EXPECT_EQ(sim.counters().integrated_particles, steps * (256u - 16u)) << method_name(method);
    EXPECT_EQ(sim.counters().pin_updates, steps * 16u) << method_name(method);
    EXPECT_EQ(sim.pins(id).size(), 16u);
  }
}

// Turning a skip off does the skipped work, and changes no bit of the result: for every method,
// a cloth with undamped shear springs, no wind, its top edge pinned and a far sphere.
TEST(Skips, EachSkipTurnedOffDoesMoreWorkForTheSameBits) {
  for (Method method : {Method::rk4, Method::symplectic_euler, Method::velocity_verlet, Method::dopri5}) {
    const auto run = [method](const Skips& skips, Simulation& sim) {
      ClothSpec spec = scenes::hanging_cloth(16);
      spec.pins = PinPreset::top_edge;
      spec.material.shear.damping = 0.0;
      const ClothId id = configure(sim, method).add_cloth(spec);
      scenes::perturb(sim, id, 0.01);  // out of plane, so that every force term is at work
      Obstacle ball;
      ball.center = {5.0, 0.0, 0.0};
      sim.add_obstacle(ball);
      sim.set_skips(skips);
      test::run_frames(sim, 5, 1.0 / 60.0);
      return test::state_hash(sim);
    };
    Simulation skipping;
    const std::uint64_t reference = run(Skips{}, skipping);
    const WorkCounters& done = skipping.counters();
    ASSERT_EQ(done.wind_evaluations, 0u);
    ASSERT_EQ(done.collision_tests, 0u);

    Simulation all_terms;
    EXPECT_EQ(run(Skips{false, true, true}, all_terms), reference) << method_name(method);
    EXPECT_EQ(all_terms.counters().wind_evaluations, all_terms.counters().force_evaluations);

    Simulation unculled;
    EXPECT_EQ(run(Skips{true, false, true}, unculled), reference) << method_name(method);
    EXPECT_EQ(unculled.counters().obstacles_culled, 0u);
    EXPECT_EQ(unculled.counters().collision_tests, unculled.counters().steps * (256u - 16u));

    Simulation all_particles;
    EXPECT_EQ(run(Skips{true, true, false}, all_particles), reference) << method_name(method);
    EXPECT_EQ(all_particles.counters().integrated_particles, all_particles.counters().steps * 256u);
    EXPECT_EQ(all_particles.counters().steps, done.steps);  // dopri5's error norm sees only free particles
  }
}

// Culling changes nothing even where a contact pushes a particle into an obstacle whose bounds
// missed the cloth: a flat cloth inside a sphere of radius 1 m, whose particles the sphere
// pushes out to its surface, next to a small box just beyond the cloth's edge at x = 0.94 m.
TEST(Skips, CullingChangesNothingWhereAContactPushesIntoACulledObstacle) {
  const auto run = [](bool culling, Simulation& sim) {
    ClothSpec spec;
    spec.nx = spec.ny = 9;
    spec.width = spec.height = 1.88;
    spec.origin = {-0.94, -0.94, 0.0};
    spec.forces.gravity = Vec3::Zero();
    spec.pins = PinPreset::none;
    configure(sim).add_cloth(spec);
    Obstacle sphere;
    sphere.radius = 1.0;
    sim.add_obstacle(sphere);
    Obstacle box;
    box.shape = ObstacleShape::box;
    box.center = {1.05, 0.0, 0.0};
    box.half_extents = {0.1, 0.1, 0.1};
    sim.add_obstacle(box);
    Skips skips;
    skips.obstacle_culling = culling;
    sim.set_skips(skips);
    test::run_frames(sim, 1, 1.0 / 60.0);
    return test::state_hash(sim);
  };
  Simulation culled, unculled;
  EXPECT_EQ(run(true, culled), run(false, unculled));
  EXPECT_GT(culled.counters().obstacles_culled, 0u);
  EXPECT_LT(culled.counters().collision_tests, unculled.counters().collision_tests);
}

// A damped 12 x 12 cloth hanging from its top edge, which falls asleep within 10 s.
ClothSpec settling_cloth() {
  ClothSpec spec = scenes::hanging_cloth(12);
  spec.pins = PinPreset::top_edge;
  spec.forces.damping = 0.02;
  return spec;
}

ClothId add_sleeping_cloth(Simulation& sim) {
  const ClothId id = sim.add_cloth(settling_cloth());
  sim.set_sleep(SleepSettings{true, 1e-4, 0.5});
  test::run_frames(sim, 10 * 60, 1.0 / 60.0);
  return id;
}

TEST(Skips, ClothAtRestSleepsAndWakesOnChange) {
  Simulation sim;
  const ClothId id = add_sleeping_cloth(sim);
  ASSERT_TRUE(sim.asleep(id));
  const std::uint64_t steps = sim.counters().steps;
  const std::uint64_t hash = test::state_hash(sim);
  test::run_frames(sim, 60, 1.0 / 60.0);
  EXPECT_EQ(sim.counters().steps, steps);  // not stepped
  EXPECT_GE(sim.counters().sleeping_skips, 60u);
  EXPECT_EQ(test::state_hash(sim), hash);  // and unchanged

  // Its rest state is the state a never-sleeping cloth reaches, to within the sleep speed.
  Simulation awake;
  const ClothId other = awake.add_cloth(settling_cloth());
  awake.set_sleep(SleepSettings{false});
  test::run_frames(awake, 11 * 60, 1.0 / 60.0);
  EXPECT_LT((awake.positions(other) - sim.positions(id)).abs().maxCoeff(), 1e-3);

  // A parameter change wakes it.
  ExternalForces forces = sim.spec(id).forces;
  forces.wind = {WindModel::viscous, {0, 0, 2}, 0.001};
  sim.set_forces(id, forces);
  EXPECT_FALSE(sim.asleep(id));
  test::run_frames(sim, 5, 1.0 / 60.0);
  EXPECT_GT(sim.counters().steps, steps);
}

TEST(Skips, MovingObstacleWakesASleepingCloth) {
  Simulation sim;
  const ClothId id = add_sleeping_cloth(sim);
  ASSERT_TRUE(sim.asleep(id));
  Obstacle ball;
  ball.center = {0.0, 0.5, 3.0};
  ball.radius = 0.2;
  ball.velocity = {0.0, 0.0, -2.0};                   // reaches the cloth after about 1.4 s
  const ObstacleId ball_id = sim.add_obstacle(ball);  // adding it wakes everything
  test::run_frames(sim, 60, 1.0 / 60.0);
  EXPECT_TRUE(sim.asleep(id));  // far away: back to sleep
  test::run_frames(sim, 60, 1.0 / 60.0);
  EXPECT_FALSE(sim.asleep(id));  // the ball came close and woke it
  EXPECT_GT(sim.obstacle(ball_id).center.z(), -1.1);
}

}  // namespace
}  // namespace drape
