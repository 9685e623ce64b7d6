// Wind pushes a hanging cloth downwind, in both wind models.

#include <gtest/gtest.h>

#include <cmath>

#include "drape/core/scenes.hpp"
#include "test_support.hpp"

namespace drape {
namespace {

// Mean displacement (m) of the particles of a 16 x 16 cloth hanging from its top edge in the
// xy-plane, after 1 s of wind blowing along +z at 5 m/s.
Vec3 mean_drift(WindModel model, double coefficient) {
  Simulation sim;
  ClothSpec spec = scenes::hanging_cloth(16);
  spec.pins = PinPreset::top_edge;
  spec.forces.damping = 0.002;
  spec.forces.wind = {model, {0.0, 0.0, 5.0}, coefficient};
  const ClothId id = sim.add_cloth(spec);
  Stepping stepping;
  stepping.auto_dt = true;
  sim.set_stepping(stepping);
  const Field3 start = sim.positions(id);
  test::run_frames(sim, 60, 1.0 / 60.0);
  EXPECT_FALSE(sim.health(id).diverged) << sim.health(id).reason;
  return (sim.positions(id) - start).colwise().mean().transpose().matrix();
}

TEST(Wind, ViscousWindPushesDownwind) {
  const Vec3 drift = mean_drift(WindModel::viscous, 0.002);
  EXPECT_GT(drift.z(), 0.05);
  EXPECT_NEAR(drift.x(), 0.0, 1e-9);  // symmetric cloth, wind along its normal
}

TEST(Wind, AerodynamicWindPushesDownwind) {
  const Vec3 drift = mean_drift(WindModel::aerodynamic, 1.0);
  EXPECT_GT(drift.z(), 0.05);
  // Every quad is cut along the same diagonal, which breaks the left-right symmetry slightly.
  EXPECT_LT(std::abs(drift.x()), 1e-2 * drift.z());
}

TEST(Wind, AerodynamicWindActsOnlyAlongTheNormal) {
  // Air sliding along the plane of a flat cloth exerts no force on it.
  Simulation sim;
  ClothSpec spec = scenes::hanging_cloth(8);
  spec.forces.gravity = Vec3::Zero();
  spec.forces.wind = {WindModel::aerodynamic, {3.0, 2.0, 0.0}, 1.0};
  const ClothId id = sim.add_cloth(spec);
  const Field3 start = sim.positions(id);
  test::run_frames(sim, 10, 1.0 / 60.0);
  EXPECT_EQ(sim.counters().wind_evaluations, sim.counters().force_evaluations);  // the pass ran
  EXPECT_LT((sim.positions(id) - start).abs().maxCoeff(), 1e-12);
}

}  // namespace
}  // namespace drape
