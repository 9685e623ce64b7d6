// Collisions: no penetration, and Coulomb friction on both sides of tan(theta) = mu_s.

#include <gtest/gtest.h>

#include <cmath>

#include "drape/core/scenes.hpp"
#include "test_support.hpp"

namespace drape {
namespace {

// Largest penetration depth of any particle into the obstacle, m.
double deepest(const Simulation& sim, ClothId id, const Obstacle& o) {
  double worst = 0.0;
  for (Eigen::Index p = 0; p < sim.positions(id).rows(); ++p) {
    if (auto hit = penetration(o, sim.positions(id).row(p).transpose())) worst = std::max(worst, hit->depth);
  }
  return worst;
}

// A horizontal 1 m cloth of n x n particles at y = 0.6 m, free to fall.
ClothSpec falling_cloth(int n) {
  ClothSpec spec = scenes::swinging_cloth(n, 800.0, 1e-3, 0.05);
  spec.pins = PinPreset::none;
  spec.origin = {-0.5, 0.6, 0.5};
  return spec;
}

// Drops a 24 x 24 falling_cloth() onto an obstacle below it and checks every frame that no
// particle is inside. Returns the lowest particle height at the end. With `linearised`, the
// implicit method takes the linearised step with conjugate gradients at 1e-2 (the production
// solvers'), which solves once per step and once more per contact round (at most two a step).
double drop_onto(const Obstacle& obstacle, Method method = Method::rk4, bool linearised = false) {
  Simulation sim;
  const ClothId id = sim.add_cloth(falling_cloth(24));
  sim.add_obstacle(obstacle);
  Stepping stepping;
  stepping.method = method;
  if (is_implicit(method)) stepping.substeps = 2;  // two steps per frame: no stability limit
  if (linearised) use_linearised_step(stepping);
  sim.set_stepping(stepping);
  double worst = 0.0;
  for (int frame = 0; frame < 90; ++frame) {
    sim.advance(1.0 / 60.0);
    worst = std::max(worst, deepest(sim, id, obstacle));
  }
  EXPECT_FALSE(sim.health(id).diverged) << sim.health(id).reason;
  EXPECT_LT(worst, 1e-9) << obstacle_shape_name(obstacle.shape) << ", " << method_name(method);
  if (linearised) {
    const WorkCounters& c = sim.counters();
    EXPECT_EQ(c.newton_failures, 0u);
    // One solve a step taken, and steps counts a step taken again for a contact round too.
    EXPECT_EQ(c.linear_solves, c.steps);
    EXPECT_LE(c.contact_rounds, 2 * (c.steps - c.contact_rounds));
  }
  return sim.positions(id).col(1).minCoeff();
}

TEST(Collisions, ClothDroppedOntoASphereStaysOutside) {
  Obstacle ball;
  ball.shape = ObstacleShape::sphere;
  ball.center = {0.0, 0.0, 0.0};
  ball.radius = 0.3;
  // The cloth drapes over the ball: its middle rests on top, its edges hang lower.
  EXPECT_LT(drop_onto(ball), 0.2);
}

TEST(Collisions, ClothDroppedOntoARotatedBoxStaysOutside) {
  Obstacle box;
  box.shape = ObstacleShape::box;
  box.center = {0.0, 0.0, 0.0};
  box.half_extents = {0.2, 0.15, 0.2};
  box.rotation = Eigen::AngleAxisd(0.4, Vec3::UnitY()).toRotationMatrix() *
                 Eigen::AngleAxisd(0.2, Vec3::UnitX()).toRotationMatrix();
  EXPECT_LT(drop_onto(box), 0.1);
}

// An upright capped cylinder of radius r and half height h at c.
Obstacle cylinder(const Vec3& c, double r, double h) {
  Obstacle o;
  o.shape = ObstacleShape::cylinder;
  o.center = c;
  o.radius = r;
  o.half_height = h;
  return o;
}

TEST(Collisions, ClothDroppedOntoATableStaysOutsideAndHangsOverItsEdge) {
  Obstacle table = cylinder(Vec3::Zero(), 0.3, 0.05);
  // The middle rests on the top at y = 0.05; the corners hang well below it.
  EXPECT_LT(drop_onto(table), -0.1);
  // Tilted, it still keeps the cloth out.
  table.rotation = Eigen::AngleAxisd(0.3, Vec3::UnitX()).toRotationMatrix();
  EXPECT_LT(drop_onto(table), -0.1);
}

TEST(Collisions, ACylinderPushesOutThroughTheNearerOfItsSideAndItsCaps) {
  Obstacle c = cylinder({1.0, 2.0, 3.0}, 0.5, 0.2);
  c.rotation = Eigen::AngleAxisd(kPi / 2, Vec3::UnitZ()).toRotationMatrix();  // its axis along -x
  ASSERT_EQ(validate(c), "");
  // Near the rim, mid-height: out along the radius (here +y, perpendicular to the axis).
  const auto side = penetration(c, c.center + Vec3(0.05, 0.45, 0.0));
  ASSERT_TRUE(side);
  EXPECT_NEAR((side->normal - Vec3::UnitY()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(side->depth, 0.05, 1e-12);
  EXPECT_NEAR((side->surface - (c.center + Vec3(0.05, 0.5, 0.0))).norm(), 0.0, 1e-12);
  // Near a cap, near the axis: out through the cap, along the axis.
  const auto cap = penetration(c, c.center + Vec3(-0.18, 0.1, 0.0));
  ASSERT_TRUE(cap);
  EXPECT_NEAR((cap->normal + Vec3::UnitX()).norm(), 0.0, 1e-12);  // the local +y cap, turned to face -x
  EXPECT_NEAR(cap->depth, 0.02, 1e-12);
  EXPECT_FALSE(penetration(c, c.center + Vec3(0.0, 0.51, 0.0)));
  EXPECT_FALSE(penetration(c, c.center + Vec3(0.21, 0.0, 0.0)));
  // Its bounds hold every point of its surface, tightly.
  const Aabb box = bounds(c);
  EXPECT_NEAR((box.lo - (c.center - Vec3(0.2, 0.5, 0.5))).norm(), 0.0, 1e-12);
  EXPECT_NEAR((box.hi - (c.center + Vec3(0.2, 0.5, 0.5))).norm(), 0.0, 1e-12);
  c.half_height = 0.0;
  EXPECT_NE(validate(c).find("half_height"), std::string::npos);
}

TEST(Collisions, AParticleCarriedPastTheMiddleOfAThinBoxOrTableComesOutWhereItCameIn) {
  Obstacle slab;
  slab.shape = ObstacleShape::box;
  slab.half_extents = {0.5, 0.02, 0.5};
  // From above to below the middle: the nearest face is the bottom, the way in the top.
  const Vec3 above(0.1, 0.05, 0.0), past(0.1, -0.01, 0.0);
  ASSERT_TRUE(penetration(slab, past));
  EXPECT_EQ(penetration(slab, past)->normal, Vec3(0.0, -1.0, 0.0));
  const auto in = penetration(slab, above, slab, past, true);
  ASSERT_TRUE(in);
  EXPECT_EQ(in->normal, Vec3(0.0, 1.0, 0.0));
  EXPECT_NEAR(in->depth, 0.03, 1e-15);
  EXPECT_NEAR((in->surface - Vec3(0.1, 0.02, 0.0)).norm(), 0.0, 1e-15);
  // Inside at the start already: the nearest face, as without the path.
  const auto deep = penetration(slab, Vec3(0.1, 0.001, 0.0), slab, past, true);
  ASSERT_TRUE(deep);
  EXPECT_EQ(deep->normal, Vec3(0.0, -1.0, 0.0));
  EXPECT_NEAR(deep->depth, 0.01, 1e-15);
  // Through the box within the step, out below it: held at the top all the same, as deep as
  // it got behind it, when paths through count (the implicit methods' steps); past its side,
  // no contact.
  EXPECT_FALSE(penetration(slab, above, slab, Vec3(0.1, -0.03, 0.0), false));
  const auto through = penetration(slab, above, slab, Vec3(0.1, -0.03, 0.0), true);
  ASSERT_TRUE(through);
  EXPECT_EQ(through->normal, Vec3(0.0, 1.0, 0.0));
  EXPECT_NEAR(through->depth, 0.05, 1e-15);
  EXPECT_NEAR((through->surface - Vec3(0.1, 0.02, 0.0)).norm(), 0.0, 1e-15);
  EXPECT_FALSE(penetration(slab, Vec3(0.6, 0.05, 0.0), slab, Vec3(0.6, -0.03, 0.0), true));
  // The same through a ball.
  Obstacle ball;
  ball.shape = ObstacleShape::sphere;
  ball.radius = 0.05;
  const auto shot = penetration(ball, Vec3(0.0, 0.1, 0.0), ball, Vec3(0.0, -0.1, 0.0), true);
  ASSERT_TRUE(shot);
  EXPECT_NEAR((shot->normal - Vec3::UnitY()).norm(), 0.0, 1e-15);
  EXPECT_NEAR(shot->depth, 0.15, 1e-15);
  EXPECT_FALSE(penetration(ball, Vec3(0.06, 0.1, 0.0), ball, Vec3(0.06, -0.1, 0.0), true));
  // A box that rose 4 cm onto a particle at rest: its motion is taken out, so the particle came
  // in through the top although it is nearer the bottom.
  Obstacle was = slab;
  was.center.y() = -0.04;
  const Vec3 still(0.1, -0.005, 0.0);
  const auto lifted = penetration(was, still, slab, still, true);
  ASSERT_TRUE(lifted);
  EXPECT_EQ(lifted->normal, Vec3(0.0, 1.0, 0.0));
  EXPECT_NEAR(lifted->depth, 0.025, 1e-15);
  // A table top: in through its side just under the top (nearest is the cap), and through its
  // cap past its middle (nearest is the bottom cap).
  const Obstacle table = cylinder(Vec3::Zero(), 0.5, 0.1);
  const auto side = penetration(table, Vec3(0.6, 0.08, 0.0), table, Vec3(0.45, 0.08, 0.0), true);
  ASSERT_TRUE(side);
  EXPECT_NEAR((side->normal - Vec3::UnitX()).norm(), 0.0, 1e-15);
  EXPECT_NEAR(side->depth, 0.05, 1e-15);
  EXPECT_NEAR((side->surface - Vec3(0.5, 0.08, 0.0)).norm(), 0.0, 1e-15);
  const auto cap = penetration(table, Vec3(0.2, 0.15, 0.0), table, Vec3(0.2, -0.03, 0.0), true);
  ASSERT_TRUE(cap);
  EXPECT_EQ(cap->normal, Vec3(0.0, 1.0, 0.0));
  EXPECT_NEAR(cap->depth, 0.13, 1e-15);
}

// A cloth falls 0.6 m onto a box 3 cm thick at one implicit step per frame: it arrives at
// 3.4 m/s, 5.7 cm a step, so that its particles would end a step below the box's middle or
// past the box altogether. None goes through: the middle of the cloth lies flat on the top,
// hardly stretched, with its edges hanging over.
TEST(Collisions, ImplicitMethodsAtOneStepPerFrameLandOnAThinBoxNotThroughIt) {
  Obstacle slab;
  slab.shape = ObstacleShape::box;
  slab.half_extents = {0.3, 0.015, 0.3};
  for (Method method : {Method::backward_euler, Method::bdf2}) {
    Simulation sim;
    const int n = 24;
    const ClothId id = sim.add_cloth(falling_cloth(n));
    sim.add_obstacle(slab);
    Stepping stepping;
    stepping.method = method;
    stepping.substeps = 1;
    sim.set_stepping(stepping);
    double worst = 0.0, most_strain = 0.0;
    for (int frame = 0; frame < 60; ++frame) {
      sim.advance(1.0 / 60.0);
      ASSERT_FALSE(sim.health(id).diverged) << method_name(method) << ": " << sim.health(id).reason;
      worst = std::max(worst, deepest(sim, id, slab));
      if (frame >= 30) most_strain = std::max(most_strain, sim.max_strain(id));
    }
    EXPECT_LT(worst, 1e-9) << method_name(method);
    EXPECT_LT(most_strain, 0.06) << method_name(method);
    const Field3& x = sim.positions(id);
    for (int j = 6; j < n - 6; ++j) {  // the middle, |x|, |z| < 0.24 m: on the top
      for (int i = 6; i < n - 6; ++i) {
        EXPECT_GE(x(j * n + i, 1), 0.015 - 1e-9) << method_name(method) << ": (" << i << ", " << j << ")";
        EXPECT_LT(x(j * n + i, 1), 0.03) << method_name(method) << ": (" << i << ", " << j << ")";
      }
    }
    EXPECT_LT(x.col(1).minCoeff(), 0.01) << method_name(method);  // the edges hang over
    EXPECT_GT(sim.counters().contact_rounds, 0u) << method_name(method);
  }
}

TEST(Collisions, ClothDroppedOntoTheGroundLiesOnIt) {
  Obstacle ground;
  ground.shape = ObstacleShape::plane;
  ground.center = {0.0, 0.1, 0.0};
  EXPECT_NEAR(drop_onto(ground), 0.1, 1e-9);
}

// The implicit methods hold what touches an obstacle inside their steps, and resolve contacts
// after each step as the explicit ones do.
TEST(Collisions, ImplicitMethodsDropOntoASphereAndTheGround) {
  Obstacle ball;
  ball.shape = ObstacleShape::sphere;
  ball.radius = 0.3;
  Obstacle ground;
  ground.shape = ObstacleShape::plane;
  ground.center = {0.0, 0.1, 0.0};
  for (Method method : {Method::backward_euler, Method::bdf2, Method::implicit_midpoint}) {
    EXPECT_LT(drop_onto(ball, method), 0.2) << method_name(method);
  }
  EXPECT_LT(drop_onto(ball, Method::backward_euler, true), 0.2) << "linearised";
  EXPECT_NEAR(drop_onto(ground, Method::bdf2), 0.1, 1e-9);
}

// Two particles joined by a spring across the slope rest on a plane inclined by theta, with
// mu_s = 0.5 and mu_k = 0.3. Returns the down-slope displacement (m) and speed after t seconds.
struct Slide {
  double distance;
  double speed;
};
Slide slide(double theta, double t) {
  Simulation sim;
  sim.set_sleep(SleepSettings{false});
  const Vec3 normal(std::sin(theta), std::cos(theta), 0.0);
  const Vec3 downhill(std::cos(theta), -std::sin(theta), 0.0);
  ClothSpec pair = test::two_particles(0.1, 100.0, 0.0, 0.01);
  pair.u_axis = Vec3::UnitZ();
  pair.v_axis = downhill;
  pair.forces.gravity = {0.0, -9.8, 0.0};
  const ClothId id = sim.add_cloth(pair);
  Obstacle slope;
  slope.shape = ObstacleShape::plane;
  slope.center = Vec3::Zero();
  slope.normal = normal;
  slope.contact = {0.5, 0.3, 0.0, 0.0};
  sim.add_obstacle(slope);
  Stepping stepping;
  stepping.dt = 1e-3;
  sim.set_stepping(stepping);
  const Field3 start = sim.positions(id);
  test::run_frames(sim, static_cast<int>(std::lround(t * 100)), 0.01);
  return {(sim.positions(id).row(0) - start.row(0)).matrix().dot(downhill),
          sim.velocities(id).row(0).matrix().dot(downhill)};
}

TEST(Collisions, StaticFrictionHoldsBelowTheFrictionAngle) {
  const Slide s = slide(std::atan(0.45), 1.0);  // tan(theta) = 0.45 < mu_s
  EXPECT_LT(std::abs(s.distance), 1e-12);
  EXPECT_LT(std::abs(s.speed), 1e-12);
}

TEST(Collisions, KineticFrictionSlidesAboveTheFrictionAngle) {
  const double theta = std::atan(0.55);  // tan(theta) = 0.55 > mu_s
  const double t = 0.5;
  const double a = 9.8 * (std::sin(theta) - 0.3 * std::cos(theta));  // m/s^2
  const Slide s = slide(theta, t);
  EXPECT_NEAR(s.speed, a * t, 1e-9 * a * t);
  EXPECT_NEAR(s.distance, 0.5 * a * t * t, 1e-6 * a * t * t);
}

TEST(Collisions, MovingBallCarriesTheClothWithoutPenetrating) {
  Simulation sim;
  sim.set_sleep(SleepSettings{false});
  ClothSpec spec = scenes::swinging_cloth(16, 500.0, 1e-3, 0.05);
  spec.pins = PinPreset::none;
  spec.forces.gravity = Vec3::Zero();
  spec.origin = {-0.5, 0.0, 0.5};
  const ClothId id = sim.add_cloth(spec);
  Obstacle ball;
  ball.shape = ObstacleShape::sphere;
  ball.center = {0.0, -0.3, 0.0};
  ball.radius = 0.2;
  ball.velocity = {0.0, 1.0, 0.0};
  const ObstacleId ball_id = sim.add_obstacle(ball);
  for (int frame = 0; frame < 30; ++frame) {  // the ball's top rises from -0.1 to 0.4 m
    sim.advance(1.0 / 60.0);
    EXPECT_LT(deepest(sim, id, sim.obstacle(ball_id)), 1e-9);
  }
  EXPECT_NEAR(sim.obstacle(ball_id).center.y(), 0.2, 1e-12);
  EXPECT_GT(sim.positions(id).col(1).mean(), 0.2);  // the cloth went up with it
}

// A pair of particles lying on the ground while the ground slides along x at 1 m/s (across the
// spring, which stays at rest): friction
// acts on the velocity relative to the ground, so they accelerate at mu_k g until they move
// with it, then stick.
// Two particles 0.1 m apart along x, resting at the origin on whatever plane follows, in gravity.
ClothId add_resting_pair(Simulation& sim) {
  sim.set_sleep(SleepSettings{false});
  ClothSpec pair = test::two_particles(0.1, 100.0, 0.0, 0.01);
  pair.forces.gravity = {0.0, -9.8, 0.0};
  return sim.add_cloth(pair);
}

TEST(Collisions, FrictionUsesTheObstacleVelocity) {
  Simulation sim;
  const ClothId id = add_resting_pair(sim);
  Obstacle belt;
  belt.shape = ObstacleShape::plane;
  belt.velocity = {1.0, 0.0, 0.0};
  belt.contact = {0.5, 0.4, 0.0, 0.0};
  sim.add_obstacle(belt);
  Stepping stepping;
  stepping.dt = 1e-3;
  sim.set_stepping(stepping);
  test::run_frames(sim, 10, 0.01);
  EXPECT_NEAR(sim.velocities(id)(0, 0), 0.4 * 9.8 * 0.1, 1e-9);  // sliding: a = mu_k g
  test::run_frames(sim, 40, 0.01);
  EXPECT_NEAR(sim.velocities(id)(0, 0), 1.0, 1e-12);  // stuck to the belt
  EXPECT_NEAR(sim.velocities(id)(0, 1), 0.0, 1e-12);
  EXPECT_NEAR(sim.positions(id)(0, 1), 0.0, 1e-12);
}

// A turntable: the pair rests on the floor at 0.3 m from the axis of the floor's spin at omega
// about y. Friction drags it until it sticks, moving with the surface beneath it at omega x r
// (|v| = omega r, tangential); the floor's normal, along the spin, stays put.
TEST(Collisions, FrictionUsesTheSpinningSurfaceVelocity) {
  Simulation sim;
  const ClothId id = add_resting_pair(sim);
  Obstacle turntable;
  turntable.shape = ObstacleShape::plane;
  turntable.center = {0.0, 0.0, -0.3};  // the pair at r = (0.05 +- 0.05, 0, 0.3) from the axis
  const double omega = 2.0;             // rad/s
  turntable.angular_velocity = {0.0, omega, 0.0};
  turntable.contact = {1.0, 0.8, 0.0, 0.0};
  sim.add_obstacle(turntable);
  Stepping stepping;
  stepping.dt = 1e-3;
  sim.set_stepping(stepping);
  test::run_frames(sim, 30, 0.01);
  const Vec3 normal = sim.obstacle(0).normal;
  EXPECT_NEAR((normal - Vec3::UnitY()).norm(), 0.0, 1e-12);
  for (int p = 0; p < 2; ++p) {
    const Vec3 x = sim.positions(id).row(p).transpose(), v = sim.velocities(id).row(p).transpose();
    const Vec3 r = x - turntable.center;
    const Vec3 surface = Vec3(0.0, omega, 0.0).cross(Vec3(r.x(), 0.0, r.z()));
    EXPECT_NEAR((v - surface).norm(), 0.0, 0.02 * surface.norm()) << p;  // the pair's spring pulls them a little
    EXPECT_NEAR(x.y(), 0.0, 1e-9);
  }
}

// A cloth dropped onto a sphere spinning about the vertical at 2 rev/s is turned by friction:
// after a second its particles near the top circle the axis in the sphere's sense, none inside.
TEST(Collisions, SpinningSphereTurnsTheClothThatRestsOnIt) {
  Simulation sim;
  sim.set_sleep(SleepSettings{false});
  ClothSpec spec = scenes::swinging_cloth(16, 800.0, 1e-3, 0.05);
  spec.pins = PinPreset::none;
  spec.width = spec.height = 0.4;
  spec.origin = {-0.2, 0.35, 0.2};
  spec.self_collision = false;
  const ClothId id = sim.add_cloth(spec);
  Obstacle ball;
  ball.radius = 0.3;
  ball.angular_velocity = {0.0, 4.0 * kPi, 0.0};
  ball.contact = {0.8, 0.6, 0.0, 0.0};
  sim.add_obstacle(ball);
  double worst = 0.0, turning = 0.0;
  for (int frame = 0; frame < 60; ++frame) {
    sim.advance(1.0 / 60.0);
    worst = std::max(worst, deepest(sim, id, sim.obstacle(0)));
  }
  EXPECT_FALSE(sim.health(id).diverged) << sim.health(id).reason;
  EXPECT_LT(worst, 1e-9);
  // Mean angular velocity about y of the particles, (r x v)_y / |r_xz|^2, against omega.
  int counted = 0;
  for (Eigen::Index p = 0; p < sim.positions(id).rows(); ++p) {
    const Vec3 x = sim.positions(id).row(p).transpose(), v = sim.velocities(id).row(p).transpose();
    const double r2 = x.x() * x.x() + x.z() * x.z();
    if (r2 < 0.01 * 0.01) continue;
    turning += (x.z() * v.x() - x.x() * v.z()) / r2;
    ++counted;
  }
  turning /= counted;
  EXPECT_GT(turning, 0.3 * 4.0 * kPi) << "rad/s about y";
  EXPECT_LT(turning, 1.05 * 4.0 * kPi) << "rad/s about y";
}

// A spinning box turns its axes by omega t; a spinning sphere keeps its shape and centre.
TEST(Collisions, SpinningObstaclesTurnAboutTheirCentres) {
  Obstacle box;
  box.shape = ObstacleShape::box;
  box.center = {1.0, 0.0, 0.0};
  box.angular_velocity = {0.0, 0.0, 0.5 * kPi};  // a quarter turn per second about z
  const Obstacle later = moved(box, 1.0);
  EXPECT_NEAR((later.center - box.center).norm(), 0.0, 1e-15);
  EXPECT_NEAR((later.rotation.col(0) - Vec3::UnitY()).norm(), 0.0, 1e-12);  // x turned onto y
  EXPECT_NEAR((surface_velocity(box, {1.0, 1.0, 0.0}) - Vec3(-0.5 * kPi, 0.0, 0.0)).norm(), 0.0, 1e-15);
  Obstacle ball;
  ball.angular_velocity = {1.0, 2.0, 3.0};
  ball.velocity = {0.5, 0.0, 0.0};
  const Obstacle rolled = moved(ball, 2.0);
  EXPECT_EQ(rolled.center, Vec3(1.0, 0.0, 0.0));
  EXPECT_EQ(rolled.rotation, ball.rotation);
}

// A particle pair resting on a floor that rises at 0.5 m/s is lifted with it.
TEST(Collisions, RisingFloorLiftsWhatRestsOnIt) {
  Simulation sim;
  const ClothId id = add_resting_pair(sim);
  Obstacle floor;
  floor.shape = ObstacleShape::plane;
  floor.velocity = {0.0, 0.5, 0.0};
  sim.add_obstacle(floor);
  test::run_frames(sim, 30, 1.0 / 60.0);
  EXPECT_NEAR(sim.positions(id)(0, 1), 0.25, 1e-9);
  EXPECT_NEAR(sim.velocities(id)(0, 1), 0.5, 1e-9);
}

// A floor that appears 0.3 m above two resting particles (a deep overlap) puts them on its
// surface; the relaxation then pushes them out at c (|u| + 1 m/s), not at c d / h = 300 m/s.
TEST(Collisions, RelaxationOfADeepOverlapIsCapped) {
  for (const double floor_speed : {0.0, 0.5}) {
    Simulation sim;
    const ClothId id = add_resting_pair(sim);
    Obstacle floor;
    floor.shape = ObstacleShape::plane;
    floor.center = {0.0, 0.3, 0.0};
    floor.velocity = {0.0, floor_speed, 0.0};
    floor.contact = {0.5, 0.4, 0.0, 1.0};  // relaxation c = 1
    sim.add_obstacle(floor);
    Stepping stepping;
    stepping.dt = 1e-3;
    stepping.auto_dt = false;
    sim.set_stepping(stepping);
    sim.advance(1e-3);  // one step
    EXPECT_NEAR(sim.positions(id)(0, 1), 0.3 + floor_speed * 1e-3, 1e-12) << floor_speed;
    EXPECT_NEAR(sim.velocities(id)(0, 1), floor_speed + 1.0 * (floor_speed + 1.0), 1e-12) << floor_speed;
  }
}

}  // namespace
}  // namespace drape
