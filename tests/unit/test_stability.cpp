// The stable-step estimate against theory and against reality.

#include <gtest/gtest.h>

#include <cmath>

#include "drape/core/scenes.hpp"
#include "test_support.hpp"

namespace drape {
namespace {

TEST(Stability, AmplificationReproducesTextbookLimits) {
  const double w = 1000.0;  // rad/s
  EXPECT_LE(amplification(Method::rk4, w, 0.0, 2.82 / w), 1.0 + 1e-12);
  EXPECT_GT(amplification(Method::rk4, w, 0.0, 2.84 / w), 1.0);
  for (Method m : {Method::symplectic_euler, Method::velocity_verlet}) {
    EXPECT_LE(amplification(m, w, 0.0, 1.99 / w), 1.0 + 1e-9) << method_name(m);
    EXPECT_GT(amplification(m, w, 0.0, 2.01 / w), 1.0) << method_name(m);
  }
  EXPECT_GT(amplification(Method::explicit_euler, w, 0.0, 1e-6 / w), 1.0);  // unstable for every h
  // With damping gamma, explicit Euler is stable up to h = gamma / w^2.
  EXPECT_LE(amplification(Method::explicit_euler, w, 10.0, 0.99 * 10.0 / (w * w)), 1.0);
}

// A small step of a slow, damped mode is a matrix close to the identity; its eigenvalues must
// come out below 1 to the last digits, not 1 + 1e-8 (which once cut an estimate 300-fold).
TEST(Stability, SmallStepsOfADecayingModeDoNotGrow) {
  for (Method m : {Method::symplectic_euler, Method::rk4, Method::dopri5}) {
    for (double h = 1e-10; h < 1.0; h *= 1.1) {
      ASSERT_LE(amplification(m, 3.2e-3, 0.25, h), 1.0) << method_name(m) << " h = " << h;
    }
  }
}

// Velocity Verlet carries its last acceleration, evaluated at a predicted velocity, so on a
// damped oscillator it is a 3x3 map; its spectral radius must say where the stepper itself turns
// unstable. One particle on a spring (k = 1e3 N/m, c = 1 N s/m, m = 1e-3 kg: omega = 1000 rad/s,
// gamma = 1000 1/s, damping ratio 0.5) to a pinned one, displaced 1 mm along the spring.
TEST(Stability, VelocityVerletDampedLimitIsTheSteppers) {
  const double omega = 1e3, gamma = 1e3;
  double lo = 0.0, hi = 4.0 / omega;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (amplification(Method::velocity_verlet, omega, gamma, mid) <= 1.0 ? lo : hi) = mid;
  }
  EXPECT_LT(lo * omega, 2.0);  // damping lowers the undamped limit omega h < 2
  const auto displacement_after = [](double h) {
    Simulation sim;
    const ClothId id = sim.add_cloth(test::two_particles(0.1, 1e3, 1.0, 1e-3));
    sim.pin_at_rest(id, 0);
    sim.set_health_limits(HealthLimits::unlimited());
    sim.set_sleep(SleepSettings{false});
    Field3 x = sim.positions(id);
    x(1, 0) += 1e-3;
    sim.set_state(id, x, Field3::Zero(2, 3));
    sim.set_stepping(fixed_step(Method::velocity_verlet, h));
    sim.advance(2000 * h * (1.0 - 1e-9));  // 2000 steps
    return std::abs(sim.positions(id)(1, 0) - 0.1);
  };
  EXPECT_LT(displacement_after(0.97 * lo), 1e-6);  // decays from 1e-3 m
  EXPECT_GT(displacement_after(1.03 * lo), 1e-2);  // grows
}

// The out-of-plane mode under a strain of 1e-15 is as good as no tension: the estimate does not
// jump.
TEST(Stability, EstimateIsContinuousInStrain) {
  ClothSpec spec = scenes::hanging_cloth(8);
  spec.forces.wind = {WindModel::aerodynamic, {0, 0, 1}, 5e-4};
  const ClothModel m = make_cloth_model(spec);
  for (Method method : {Method::symplectic_euler, Method::rk4, Method::dopri5}) {
    const double relaxed = estimate_stability(m, method, 0.0).stable_dt;
    for (double strain : {1e-15, 1e-9}) {
      EXPECT_NEAR(estimate_stability(m, method, strain).stable_dt / relaxed, 1.0, 1e-6) << method_name(method);
    }
  }
}

TEST(Stability, EstimateMatchesTheoryForUndampedSprings) {
  ClothModel m = make_cloth_model(scenes::swinging_cloth(16, 1e3, 1e-3, 0.0));
  const StabilityEstimate rk4 = estimate_stability(m, Method::rk4);
  EXPECT_NEAR(rk4.stable_dt * rk4.omega_max, 2.0 * std::sqrt(2.0), 1e-6);
  const StabilityEstimate verlet = estimate_stability(m, Method::velocity_verlet);
  EXPECT_NEAR(verlet.stable_dt * verlet.omega_max, 2.0, 1e-6);
  EXPECT_EQ(estimate_stability(m, Method::explicit_euler).stable_dt, 0.0);
}

TEST(Stability, EstimateBoundsTheFiniteClothTightly) {
  for (const auto& [name, material] :
       {std::pair{"canvas", *material_preset("canvas")}, std::pair{"silk", *material_preset("silk")},
        std::pair{"knit", *material_preset("knit")}}) {
    ClothSpec spec = scenes::swinging_cloth(12);
    spec.material = material;
    const double exact = highest_mode(spec).omega;
    const double bound = estimate_stability(make_cloth_model(spec), Method::rk4).omega_max;
    EXPECT_GE(bound, exact * (1.0 - 1e-6)) << name;
    EXPECT_LE(bound, exact * 1.10) << name;
  }
}

// True when an undamped 16 x 16 swinging cloth survives 0.3 s at step dt without any of the
// core's divergence checks firing.
bool stays_stable(double dt) {
  Simulation sim;
  const ClothId id = test::add_swinging_cloth(sim, 16, Method::rk4, dt);
  for (int frame = 0; frame < 30 && !sim.health(id).diverged; ++frame) sim.advance(0.01);
  return !sim.health(id).diverged;
}

TEST(Stability, Rk4IsStableBelowTheEstimateAndCaughtAboveTheLimit) {
  Simulation probe;
  const ClothId id = probe.add_cloth(scenes::swinging_cloth(16, 1e3, 1e-3, 0.0));
  const double estimate = probe.stability(id).stable_dt;
  EXPECT_TRUE(stays_stable(0.9 * estimate));
  // Bisect for the real limit, then check that 1.5x of it is detected as divergence.
  double lo = 0.9 * estimate;
  double hi = 3.0 * estimate;
  ASSERT_FALSE(stays_stable(hi));
  for (int it = 0; it < 12; ++it) {
    const double mid = 0.5 * (lo + hi);
    (stays_stable(mid) ? lo : hi) = mid;
  }
  EXPECT_LE(estimate, lo);         // the estimate never promises more than reality
  EXPECT_GE(estimate, 0.75 * lo);  // and is not far below it
  EXPECT_FALSE(stays_stable(1.5 * lo));
}

// A free, undamped 16 x 16 cloth with shear springs 1000 times softer than the others, without
// gravity, put at rest in a sheared shape: particle (i, j) at i a u + j a w, where w makes the
// angle `angle` with u (pi / 2 at rest). Structural and flex springs keep their rest lengths,
// but at 30 degrees the two directions nearly coincide, and the lattice's highest frequency
// rises by about sqrt(1 + cos 30) = 1.37 over the rest lattice's.
ClothId add_sheared_cloth(Simulation& sim, double angle) {
  ClothSpec spec = scenes::swinging_cloth(16, 1e3, 1e-3, 0.0);
  spec.material.shear.stiffness = 1.0;
  spec.pins = PinPreset::none;
  spec.forces.gravity = Vec3::Zero();
  sim.set_sleep(SleepSettings{false});
  const ClothId id = sim.add_cloth(spec);
  const double a = spec.width / (spec.nx - 1);  // m, the lattice spacing
  Field3 x(spec.nx * spec.ny, 3);
  for (int j = 0; j < spec.ny; ++j) {
    for (int i = 0; i < spec.nx; ++i) {
      // a small out-of-plane ripple, so that every mode is present
      x.row(j * spec.nx + i) << a * (i + j * std::cos(angle)), a * j * std::sin(angle), 1e-4 * std::sin(7.0 * i + 3.0 * j);
    }
  }
  sim.set_state(id, x, Field3::Zero(x.rows(), 3));
  return id;
}

TEST(Stability, EstimateFollowsSpringsFoldedOntoOneDirection) {
  Simulation flat, sheared;
  const double rest = flat.stability(add_sheared_cloth(flat, kPi / 2)).stable_dt;
  const ClothId id = add_sheared_cloth(sheared, kPi / 6);
  EXPECT_LT(sheared.stability(id).stable_dt, rest / 1.3);
  EXPECT_GT(sheared.stability(id).stable_dt, rest / 1.6);

  // RK4 at 95 % of the rest lattice's limit blows up on the sheared cloth; the auto step, which
  // follows the shape, keeps its energy (it starts as the ripple's elastic energy).
  const auto energy_growth = [](Simulation& sim, ClothId cloth) {
    const double start = sim.energy(cloth).total();
    for (int frame = 0; frame < 20 && !sim.health(cloth).diverged; ++frame) sim.advance(0.01);
    return sim.health(cloth).diverged ? INFINITY : sim.energy(cloth).total() / start;
  };
  Simulation fixed;
  const ClothId fixed_id = add_sheared_cloth(fixed, kPi / 6);
  fixed.set_health_limits(HealthLimits::unlimited());
  fixed.set_stepping(fixed_step(Method::rk4, 0.95 * rest));
  EXPECT_GT(energy_growth(fixed, fixed_id), 10.0);
  EXPECT_NEAR(energy_growth(sheared, id), 1.0, 0.01);
}

// The same fold reached in motion: the cloth starts flat, its bottom row held and its top row
// carried sideways at 2 m/s, so that the structural directions fold together over the frames.
// The estimate after each frame must follow (below what the strain alone would give).
TEST(Stability, EstimateFollowsAFoldAsItForms) {
  Simulation sim;
  const ClothId id = add_sheared_cloth(sim, kPi / 2);
  const int n = sim.model(id).nx;
  for (int i = 0; i < n; ++i) {
    sim.pin_at_rest(id, i);  // bottom row
    const int top = (n - 1) * n + i;
    sim.pin(id, top, sim.positions(id).row(top).transpose(), Vec3(2.0, 0.0, 0.0));
  }
  const double flat = sim.stability(id).stable_dt;
  for (int frame = 0; frame < 15; ++frame) sim.advance(0.01);  // the top row moves 0.3 m of the height 1 m
  ASSERT_FALSE(sim.health(id).diverged) << sim.health(id).reason;
  const double strain_only = estimate_stability(sim.model(id), Method::rk4, sim.max_strain(id)).stable_dt;
  EXPECT_LT(sim.stability(id).stable_dt, strain_only / 1.05);
  EXPECT_LT(sim.stability(id).stable_dt, flat);
}

TEST(Stability, AutoModePicksSubstepsUnderTheBound) {
  Simulation sim;
  const ClothId id = sim.add_cloth(scenes::hanging_cloth(16));
  Stepping stepping;
  stepping.auto_dt = true;
  stepping.safety = 0.8;
  sim.set_stepping(stepping);
  const double frame = 1.0 / 60.0;
  const int n = sim.substeps_for(id, frame);
  EXPECT_LE(frame / n, 0.8 * sim.stability(id).stable_dt);
  EXPECT_GT(frame / (n - 1), 0.8 * sim.stability(id).stable_dt);
  // Stiffer springs need more substeps, right after the change.
  Material stiff = sim.spec(id).material;
  stiff.structural.stiffness *= 16.0;
  sim.set_material(id, stiff);
  EXPECT_GE(sim.substeps_for(id, frame), 2 * n);
}

}  // namespace
}  // namespace drape
