// Energy behaviour of the integrators on an undamped cloth.

#include <gtest/gtest.h>

#include <cmath>

#include "drape/core/scenes.hpp"
#include "test_support.hpp"

namespace drape {
namespace {

struct EnergyTrace {
  double max_drift_first_half = 0.0;   // max |E(t) - E(0)| / scale over the first half
  double max_drift_second_half = 0.0;  // and over the second half
  double final_drift = 0.0;
};

EnergyTrace trace(Method method, double dt, double duration, int frames) {
  Simulation sim;
  const ClothId id = test::add_swinging_cloth(sim, 12, method, dt);
  const double e0 = sim.energy(id).total();
  // Scale: the energy gravity turns into motion over the run, m g times the cloth's size.
  const double scale = 144 * 1e-3 * 9.8 * 1.0;
  EnergyTrace out;
  for (int f = 1; f <= frames; ++f) {
    sim.advance(duration / frames);
    const double drift = std::abs(sim.energy(id).total() - e0) / scale;
    (f <= frames / 2 ? out.max_drift_first_half : out.max_drift_second_half) =
        std::max(f <= frames / 2 ? out.max_drift_first_half : out.max_drift_second_half, drift);
    out.final_drift = drift;
  }
  EXPECT_FALSE(sim.health(id).diverged) << method_name(method) << ": " << sim.health(id).reason;
  return out;
}

TEST(Energy, Rk4DriftIsFarBelowExplicitEuler) {
  // At the same small step (explicit Euler is unstable for larger ones).
  const EnergyTrace rk4 = trace(Method::rk4, 2e-6, 0.05, 10);
  const EnergyTrace euler = trace(Method::explicit_euler, 2e-6, 0.05, 10);
  EXPECT_GT(euler.final_drift, 1e-7);
  EXPECT_LT(rk4.final_drift, 1e-4 * euler.final_drift);
}

TEST(Energy, SymplecticMethodsKeepEnergyBounded) {
  // Over 1 s (thousands of steps) the error oscillates but does not grow.
  for (Method method : {Method::symplectic_euler, Method::velocity_verlet}) {
    const EnergyTrace t = trace(method, 1e-4, 1.0, 40);
    EXPECT_LT(t.max_drift_first_half, 0.02) << method_name(method);
    EXPECT_LT(t.max_drift_second_half, 2.0 * t.max_drift_first_half + 1e-6) << method_name(method);
  }
}

}  // namespace
}  // namespace drape
