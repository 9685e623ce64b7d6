// Free fall, rest and pins.

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "drape/core/accelerations.hpp"
#include "drape/core/scenes.hpp"
#include "test_support.hpp"

namespace drape {
namespace {

TEST(Statics, FreeFallIsExact) {
  // Springs at rest exert nothing, so every particle falls with x = x0 + 1/2 g t^2: RK4 and
  // velocity Verlet integrate a constant acceleration exactly. What remains is rounding: rest
  // lengths are exact to an ulp, and k / m = 1e6 /s^2 turns that into ~1e-11 m/s^2.
  for (Method method : {Method::rk4, Method::velocity_verlet, Method::dopri5}) {
    Simulation sim;
    ClothSpec spec = scenes::swinging_cloth(8);
    spec.pins = PinPreset::none;
    const ClothId id = sim.add_cloth(spec);
    sim.set_stepping(fixed_step(method, 2e-4));
    const Field3 start = sim.positions(id);
    test::run_frames(sim, 30, 1.0 / 60.0);
    const double t = sim.time();
    const Vec3 g = spec.forces.gravity;
    for (Eigen::Index p = 0; p < start.rows(); ++p) {
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(sim.positions(id)(p, c), start(p, c) + 0.5 * g[c] * t * t, 1e-11) << method_name(method);
        EXPECT_NEAR(sim.velocities(id)(p, c), g[c] * t, 1e-9) << method_name(method);
      }
    }
  }
}

TEST(Statics, HangingClothSettlesToZeroNetForce) {
  Simulation sim;
  ClothSpec spec = scenes::hanging_cloth(16);
  spec.pins = PinPreset::top_edge;
  spec.forces.damping = 0.01;  // N*s/m per particle: settles in a few seconds
  const ClothId id = sim.add_cloth(spec);
  sim.set_sleep(SleepSettings{false});
  Stepping stepping;
  stepping.auto_dt = true;
  sim.set_stepping(stepping);
  test::run_frames(sim, 6 * 60, 1.0 / 60.0);
  ASSERT_FALSE(sim.health(id).diverged);
  Field3 a;
  accelerations(sim.model(id), sim.positions(id), sim.velocities(id), a);
  double worst = 0.0;  // over the free particles, m/s^2
  for (int p = 0; p < sim.model(id).nx * (sim.model(id).ny - 1); ++p) worst = std::max(worst, a.row(p).matrix().norm());
  EXPECT_LT(worst, 1e-3 * 9.8);  // spring forces balance gravity to 0.1 %
  EXPECT_LT(sim.velocities(id).abs().maxCoeff(), 1e-3);
  // It hangs below its pins and has stretched under its weight.
  EXPECT_LT(sim.positions(id).col(1).minCoeff(), sim.spec(id).origin.y());
  EXPECT_GT(sim.max_strain(id), 0.0);
}

// Edges turning about the line between their midpoints: every pin ends each step on its circle,
// at the angle omega t, for every stable method (explicit Euler has no stable step for springs
// but a vanishing one, which auto stepping would take), and holds still once it has turned by
// its angle.
TEST(Statics, TurningEdgesFollowTheirCirclesAndStopAtTheirAngle) {
  for (Method method : {Method::symplectic_euler, Method::velocity_verlet, Method::rk4, Method::dopri5}) {
    Simulation sim;
    sim.set_sleep(SleepSettings{false});
    ClothSpec spec = scenes::hanging_cloth(9);
    spec.pins = PinPreset::none;
    const double omega = kPi, angle = 1.5 * kPi;  // rad/s, rad: 1.5 s of turning
    spec.edge_pins = {{LatticeEdge::left, {omega, 0.0, 0.0}, angle}, {LatticeEdge::right, {-omega, 0.0, 0.0}, angle}};
    spec.self_collision = false;  // the pins' paths are the point here (the twist scene has contact)
    const ClothId id = sim.add_cloth(spec);
    Stepping stepping;  // auto steps, under the stable step
    stepping.method = method;
    stepping.tolerance = 1e-5;
    sim.set_stepping(stepping);
    const Field3 start = sim.positions(id);
    ASSERT_EQ(sim.pins(id).size(), 18u);
    const Vec3 pivot = Vec3(-0.5, 1.0, 0.0);  // the left edge's midpoint: x = -0.5, y from 0.5 to 1.5
    for (int frame = 1; frame <= 120; ++frame) {
      sim.advance(1.0 / 60.0);
      const double turned = std::min(omega * frame / 60.0, angle);
      for (const Pin& pin : sim.pins(id)) {
        const Vec3 p0 = start.row(pin.particle).transpose();
        const double sense = p0.x() < 0.0 ? 1.0 : -1.0;
        const Vec3 centre(p0.x(), pivot.y(), pivot.z());
        const Vec3 expected = centre + Eigen::AngleAxisd(sense * turned, Vec3::UnitX()) * (p0 - centre);
        ASSERT_NEAR((Vec3(sim.positions(id).row(pin.particle).transpose()) - expected).norm(), 0.0, 1e-9)
            << method_name(method) << " frame " << frame;
      }
    }
    EXPECT_EQ(sim.health(id).divergence_count, 0) << method_name(method);
    for (const Pin& pin : sim.pins(id)) EXPECT_EQ(pin.velocity, Vec3::Zero()) << method_name(method);
  }
}

TEST(Statics, PinnedParticlesNeverMove) {
  for (Method method : all_methods()) {
    Simulation sim;
    const ClothId id = sim.add_cloth(scenes::hanging_cloth(16));
    Stepping stepping = fixed_step(method, 2e-4);
    stepping.tolerance = 1e-5;
    sim.set_stepping(stepping);
    sim.set_sleep(SleepSettings{false});
    const Field3 start = sim.positions(id);
    test::run_frames(sim, 10, 1.0 / 60.0);
    for (const Pin& pin : sim.pins(id)) {
      EXPECT_TRUE((sim.positions(id).row(pin.particle) == start.row(pin.particle)).all()) << method_name(method);
      EXPECT_TRUE((sim.velocities(id).row(pin.particle) == 0.0).all()) << method_name(method);
    }
    // Explicit Euler is unstable at this step and diverges; its pins stayed put all the same.
    if (method != Method::explicit_euler) {
      EXPECT_FALSE(sim.health(id).diverged) << method_name(method);
    }
  }
}

TEST(Statics, KinematicPinFollowsItsPrescribedPath) {
  Simulation sim;
  const ClothId id = sim.add_cloth(scenes::hanging_cloth(12));
  const int corner = sim.pins(id).front().particle;
  const Vec3 start = sim.positions(id).row(corner).transpose();
  const Vec3 velocity(0.2, 0.0, -0.1);
  sim.pin(id, corner, start, velocity);
  sim.set_stepping(fixed_step(Method::rk4, 2e-4));
  test::run_frames(sim, 30, 1.0 / 60.0);
  const Vec3 end = sim.positions(id).row(corner).transpose();
  EXPECT_LT((end - (start + sim.time() * velocity)).norm(), 1e-12);
  EXPECT_EQ(Vec3(sim.velocities(id).row(corner).transpose()), velocity);
}

TEST(Statics, GrabDragsTheParticleToItsTarget) {
  Simulation sim;
  const ClothId id = sim.add_cloth(scenes::hanging_cloth(12));
  sim.set_stepping(fixed_step(Method::rk4, 2e-4));
  const int middle = sim.model(id).index(6, 6);
  const Vec3 target(0.3, 0.4, 0.5);
  sim.grab(id, middle, target);
  test::run_frames(sim, 60, 1.0 / 60.0);  // 1 s = 20 time constants
  EXPECT_LT((Vec3(sim.positions(id).row(middle).transpose()) - target).norm(), 1e-6);
  sim.release(id, middle);
  EXPECT_EQ(sim.pins(id).size(), 2u);  // only the two corners remain
}

}  // namespace
}  // namespace drape

namespace drape {
namespace {

TEST(Statics, AHangingChainSettlesStraightDown) {
  // A 1 x 20 column is a chain of structural and flex springs. Hung from its top, 0.3 rad off the
  // vertical, it swings and comes to rest straight down, every particle below the nail.
  for (Method method : {Method::rk4, Method::dopri5, Method::velocity_verlet}) {
    Simulation sim;
    ClothSpec chain = scenes::hanging_cloth(2);
    chain.nx = 1;
    chain.ny = 20;
    chain.width = 0.1;
    chain.origin = {0.0, 0.0, 0.0};
    chain.v_axis = {std::sin(0.3), std::cos(0.3), 0.0};  // the top, particle 19, sits at the origin's far end
    chain.pins = PinPreset::nail;
    chain.forces.damping = 0.02;
    const ClothId id = sim.add_cloth(chain);
    Stepping stepping;
    stepping.method = method;
    stepping.tolerance = 1e-5;
    sim.set_stepping(stepping);
    const Vec3 nail = sim.positions(id).row(19).transpose();
    test::run_frames(sim, 8 * 60, 1.0 / 60.0);
    ASSERT_FALSE(sim.health(id).diverged) << method_name(method) << ": " << sim.health(id).reason;
    EXPECT_LT((sim.positions(id).col(0) - nail.x()).abs().maxCoeff(), 1e-4) << method_name(method);
    EXPECT_LT(sim.positions(id).col(2).abs().maxCoeff(), 1e-12) << method_name(method);
    EXPECT_LT(sim.positions(id)(0, 1), nail.y() - 0.95) << method_name(method);  // hangs its length below
    EXPECT_LT(sim.velocities(id).abs().maxCoeff(), 1e-3) << method_name(method);
    EXPECT_GT(sim.max_strain(id), 0.0);  // stretched by its own weight
  }
}

TEST(Statics, AFullyPinnedClothIsNeverIntegrated) {
  Simulation sim;
  const ClothId id = sim.add_cloth(scenes::hanging_cloth(6));
  sim.set_sleep(SleepSettings{false});
  for (int p = 0; p < 36; ++p) sim.pin_at_rest(id, p);
  const Field3 start = sim.positions(id);
  test::run_frames(sim, 10, 1.0 / 60.0);
  EXPECT_EQ(sim.counters().integrated_particles, 0u);
  EXPECT_GT(sim.counters().steps, 0u);
  EXPECT_TRUE((sim.positions(id) == start).all());
}

}  // namespace
}  // namespace drape

namespace drape {
namespace {

// Each preset hung from its two top corners, undamped but for its springs, for 1.5 s.
struct Hang {
  double strain;   // largest structural strain
  double kinetic;  // J
  double sag;      // m, how far the middle of the top edge hangs below the pins
};
Hang hang(const std::string& preset) {
  Simulation sim;
  ClothSpec spec = scenes::hanging_cloth(16);
  spec.material = *material_preset(preset);
  spec.forces.damping = 0.0;
  const ClothId id = sim.add_cloth(spec);
  sim.set_sleep(SleepSettings{false});
  test::run_frames(sim, 90, 1.0 / 60.0);
  EXPECT_FALSE(sim.health(id).diverged) << preset << ": " << sim.health(id).reason;
  const int top_middle = sim.model(id).index(8, 15);
  const double pins_y = sim.pins(id).front().position.y();
  return {sim.max_strain(id), sim.energy(id).kinetic, pins_y - sim.positions(id)(top_middle, 1)};
}

TEST(Materials, PresetsBehaveDifferently) {
  const Hang canvas = hang("canvas");
  const Hang silk = hang("silk");
  const Hang knit = hang("knit");
  const Hang rubber = hang("rubber");
  // Knit, soft in every direction, stretches far more than the others; canvas, stiff in all
  // three, least.
  for (const Hang* other : {&canvas, &silk, &rubber}) EXPECT_GT(knit.strain, 5.0 * other->strain);
  for (const Hang* other : {&silk, &knit, &rubber}) EXPECT_GT(other->strain, canvas.strain);
  // Silk, soft in shear and bending, drapes: its top edge sags between the pins more than the
  // stiffer canvas and rubber.
  EXPECT_GT(silk.sag, 2.0 * canvas.sag);
  EXPECT_GT(silk.sag, 2.0 * rubber.sag);
  // Rubber, barely damped, keeps swinging after canvas has calmed down.
  EXPECT_GT(rubber.kinetic, 5.0 * canvas.kinetic);
}

}  // namespace
}  // namespace drape
