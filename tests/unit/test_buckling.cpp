// Buckling of compressed structural springs (buckling.hpp): the curve is the circular arc's, the
// buckled forces are conservative, a compressed strip pushes with its cells' buckling load and
// comes out of its plane under a small fraction of the linear model's load, and the stable-step
// bound still covers the buckled lattice.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "buckling.hpp"
#include "drape/core/accelerations.hpp"
#include "drape/core/simulation.hpp"
#include "drape/core/stability.hpp"
#include "gradient_check.hpp"
#include "measure.hpp"
#include "test_support.hpp"

namespace drape {
namespace {

using detail::buckled_energy_factor;
using detail::buckled_force_factor;
using detail::buckling_onset;

// The exact curve at half-angle theta of the arc: y = 1 - sin(theta) / theta and
// phi = 4 theta^3 / (sin(theta) - theta cos(theta)).
struct ArcPoint {
  double y, phi;
};
ArcPoint arc(double theta) {
  return {1.0 - std::sin(theta) / theta, 4.0 * theta * theta * theta / (std::sin(theta) - theta * std::cos(theta))};
}

TEST(Buckling, CurveFollowsTheCircularArc) {
  EXPECT_EQ(buckled_force_factor(0.0), 12.0);
  EXPECT_EQ(buckled_energy_factor(0.0), 0.0);
  for (double theta = 0.02; arc(theta).y <= detail::kBuckledEnd; theta += 0.01) {
    const ArcPoint p = arc(theta);
    ASSERT_LE(std::abs(buckled_force_factor(p.y) / p.phi - 1.0), 0.0012) << "theta " << theta << " y " << p.y;
  }
  // The small-compression slope is the series' 36/5, and the energy factor integrates phi.
  const double h = 1e-6;
  EXPECT_NEAR((buckled_force_factor(h) - buckled_force_factor(0.0)) / h, 7.2, 1e-4);
  for (double y = 0.025; y < detail::kBuckledEnd; y += 0.025) {
    EXPECT_NEAR((buckled_energy_factor(y + h) - buckled_energy_factor(y - h)) / (2.0 * h), buckled_force_factor(y),
                1e-7 * buckled_force_factor(y));
    EXPECT_LE((buckled_force_factor(y + h) - buckled_force_factor(y - h)) / (2.0 * h), detail::kMostBuckledSlope);
  }
  const double end = detail::kBuckledEnd;
  EXPECT_NEAR((buckled_force_factor(end) - buckled_force_factor(end - h)) / h, detail::kMostBuckledSlope, 1e-3);
}

// The onset is where the line k L0 y first meets the curve b phi(y): the line is below the curve
// before it and the two agree there; a spring whose line stays below the curve up to its end
// (phi(1/2) / (1/2) = 35.06) never buckles.
TEST(Buckling, OnsetIsWhereHookesLawMeetsTheCurve) {
  for (double ratio : {35.5, 60.0, 1e3, 1e6}) {  // k L0 / b
    const double k = 2.0, rest = 0.01, b = k * rest / ratio;
    const double onset = buckling_onset(k, rest, b);
    ASSERT_LT(onset, 1.0) << ratio;
    EXPECT_NEAR(k * rest * onset, b * buckled_force_factor(onset), 1e-12 * b * buckled_force_factor(onset)) << ratio;
    // A spring that buckles is stiffer in Hooke's law than anywhere on the curve.
    EXPECT_GT(k * rest, detail::kMostBuckledSlope * b) << ratio;
    for (double y = 0.0; y < onset; y += onset / 64.0) EXPECT_LT(k * rest * y, b * buckled_force_factor(y)) << ratio;
  }
  EXPECT_EQ(buckling_onset(2.0, 0.01, 2.0 * 0.01 / 34.5), 1.0);
}

// A preset fabric, with buckling or not, flat in the xy plane without gravity.
ClothSpec strip(int nx, int ny, double width, double height, const char* preset, bool buckling) {
  ClothSpec spec = test::flat_sheet(nx, ny, width, height);
  spec.fabric = fabric_preset(preset);
  spec.fabric->buckling = buckling;
  return spec;
}

// The buckled forces are the gradient of the energy (detail::spring_energy), at a random
// compressed shape in which springs of both directions are past their onset and others not.
void expect_forces_are_the_energys_gradient(double u_scale, double v_scale) {
  ClothSpec spec = strip(7, 6, 0.3, 0.25, "cotton", true);
  spec.fabric->stretch_damping = spec.fabric->shear_damping = 0.0;
  const ClothModel m = make_cloth_model(spec);
  std::mt19937 rng(11);
  std::normal_distribution<double> jitter(0.0, 2e-3);
  Field3 x = initial_positions(spec);
  x.col(0) *= u_scale;
  x.col(1) *= v_scale;
  for (int p = 0; p < x.rows(); ++p) {
    for (int c = 0; c < 3; ++c) x(p, c) += jitter(rng);
  }
  int buckled[2] = {0, 0}, straight = 0, past_end = 0;
  detail::for_each_spring(m, [&](const SpringFamily& fam, int p, int q, double) {
    if (fam.type != SpringType::structural) return;
    const double compression = 1.0 - detail::spring_length(x, p, q) / fam.rest_length;
    compression > fam.buckling_onset ? ++buckled[fam.dj] : ++straight;
    past_end += compression > detail::kBuckledEnd;
  });
  ASSERT_GT(buckled[0], 0);
  ASSERT_GT(buckled[1], 0);
  ASSERT_GT(straight, 0);
  ASSERT_EQ(past_end > 0, u_scale < 0.5) << u_scale;
  test::expect_forces_are_the_energys_gradient(m, x, 1e-7);
}

// The energy is continuous where the law changes: at the onset and at the curve's end.
TEST(Buckling, EnergyIsContinuousWhereTheLawChanges) {
  const ClothModel m = make_cloth_model(strip(9, 9, 0.5, 0.5, "cotton", true));
  const SpringFamily& u = m.springs[0];
  ASSERT_TRUE(u.buckles());
  for (double y : {u.buckling_onset, detail::kBuckledEnd}) {
    const double delta = 1e-6 * y;
    const double below = detail::spring_energy(u, u.rest_length * (1.0 - (y - delta)));
    const double above = detail::spring_energy(u, u.rest_length * (1.0 - (y + delta)));
    const double force = y == u.buckling_onset ? u.stiffness * u.rest_length * y
                                               : u.buckling_load * buckled_force_factor(y);  // N, there
    // Across 2 delta L0 the energy grows by the force times that, to first order (a jump, of the
    // order of the energy itself, would be a million times more).
    EXPECT_NEAR(above - below, force * 2.0 * delta * u.rest_length, 1e-2 * force * 2.0 * delta * u.rest_length) << y;
  }
}

TEST(Buckling, BuckledForcesAreTheEnergysGradient) {
  // Compressed to 80 % and 90 %: on the buckled curve; to 40 %: past its end along u.
  expect_forces_are_the_energys_gradient(0.8, 0.9);
  expect_forces_are_the_energys_gradient(0.4, 0.9);
}

// A flat strip compressed uniformly along u by e: each interior particle of the free edge is
// pushed out by its u spring's buckled load b phi(e), b = B_u s_v / s_u^2 (past the curve's end
// at 1/2, b phi(1/2) + k_u s_u (e - 1/2)), plus its two shear springs' linear push; at every
// resolution. Without buckling the u spring pushes k_u s_u e.
void expect_compressed_edge_push(double e) {
  for (int n : {9, 17, 33}) {
    for (bool buckling : {true, false}) {
      const ClothSpec spec = strip(n, n, 0.5, 0.5, "cotton", buckling);
      const ClothModel m = make_cloth_model(spec);
      Field3 x = initial_positions(spec);
      x.col(0) *= 1.0 - e;
      Field3 a;
      accelerations(m, x, Field3::Zero(x.rows(), 3), a);
      const SpringFamily& u = m.springs[0];
      const SpringFamily& diagonal = m.springs[2];
      const double su = m.cell_u, sv = m.cell_v;
      const double diagonal_now = std::hypot(su * (1.0 - e), sv);
      const double shear_push = 2.0 * diagonal.stiffness * (diagonal.rest_length - diagonal_now) * su * (1.0 - e) / diagonal_now;
      const double end = detail::kBuckledEnd;
      const double u_push = buckling ? spec.fabric->bending_u * sv / (su * su) * buckled_force_factor(std::min(e, end)) +
                                           u.stiffness * su * std::max(0.0, e - end)
                                     : u.stiffness * su * e;
      if (buckling) {
        ASSERT_LT(u.buckling_onset, e) << n;
      }
      for (int j = 1; j + 1 < n; ++j) {
        ASSERT_NEAR(m.particle_mass(m.index(n - 1, j)) * a(m.index(n - 1, j), 0), u_push + shear_push,
                    1e-9 * (u_push + shear_push))
            << n;
      }
    }
  }
}

TEST(Buckling, CompressedCellPushesWithItsBucklingLoad) {
  for (double e : {0.05, 0.6}) expect_compressed_edge_push(e);
}

// A strip of 10 x 2 cells of `cell` (m), perturbed out of its plane by 0.1 mm, held at both ends,
// one end pushed one cell (10 %) towards the other in 0.25 s. Both models bend out of the plane,
// but the linear one first compresses in it and carries the larger load; the buckling strip gives
// way at its cells' buckling load, 12 B s_v / s_u^2 per line.
struct PushedStrip {
  double most_load = 0.0;  // N, largest push of the strip on the moving end
  double bulge = 0.0;      // m, largest |z| at the end
};
PushedStrip push_strip(const char* preset, double cell, bool buckling) {
  Simulation sim;
  sim.set_sleep(SleepSettings{false});
  const ClothSpec spec = strip(11, 3, 10.0 * cell, 2.0 * cell, preset, buckling);
  const ClothId id = sim.add_cloth(spec);
  Field3 x = sim.positions(id);
  const int nx = spec.nx;
  for (int p = 0; p < x.rows(); ++p) x(p, 2) = 1e-4 * std::sin(kPi * (p % nx) / (nx - 1));
  sim.set_state(id, x, Field3::Zero(x.rows(), 3));
  const double speed = cell / 0.25;  // m/s
  for (int j = 0; j < spec.ny; ++j) {
    sim.pin_at_rest(id, j * nx);
    const int end = j * nx + nx - 1;
    sim.pin(id, end, sim.positions(id).row(end).transpose(), Vec3(-speed, 0.0, 0.0));
  }
  PushedStrip out;
  for (int f = 0; f < 60; ++f) {
    sim.advance(1.0 / 240.0);
    Field3 a;
    accelerations(sim.model(id), sim.positions(id), sim.velocities(id), a);
    double load = 0.0;
    for (int j = 0; j < spec.ny; ++j) load += sim.model(id).particle_mass(j * nx + nx - 1) * a(j * nx + nx - 1, 0);
    out.most_load = std::max(out.most_load, load);
  }
  EXPECT_FALSE(sim.health(id).diverged) << sim.health(id).reason;
  out.bulge = sim.positions(id).col(2).cwiseAbs().maxCoeff();
  return out;
}

// Limp silk at a 1.5 cm lattice and cotton at 3 cm: the buckling strip comes out of its plane (by
// more than a quarter of its width) under a tenth and a fifth of the linear one's load. (Where a cell's buckling load
// exceeds what the push reaches, as for cotton at 5 mm cells, the two are alike: the lattice
// then resolves the buckling itself.)
TEST(Buckling, PushedStripBucklesUnderAFractionOfTheLinearLoad) {
  const struct {
    const char* preset;
    double cell;
    double most_ratio;
  } cases[] = {{"silk", 0.015, 0.1}, {"cotton", 0.03, 0.2}};
  for (const auto& c : cases) {
    const PushedStrip buckled = push_strip(c.preset, c.cell, true);
    const PushedStrip linear = push_strip(c.preset, c.cell, false);
    EXPECT_LT(buckled.most_load, c.most_ratio * linear.most_load) << c.preset;
    EXPECT_GT(buckled.bulge, 2.0 * c.cell * 0.25) << c.preset;  
  }
}

// Buckling costs no step size on a preset: for every preset at every resolution the stable-step
// estimate with buckling (which also analyses the lattice with the buckling springs' stiffness
// taken out) is the estimate without it. A heavily damped fabric is where the second analysis
// binds: its buckled springs leave only their damping, and the step is then shorter.
TEST(Buckling, PresetsKeepTheirStableStepAndHeavyDampingShortensIt) {
  for (const std::string& name : fabric_preset_names()) {
    for (int n : {16, 64, 128}) {
      for (Method method : {Method::rk4, Method::symplectic_euler, Method::dopri5}) {
        ClothSpec spec = strip(n, n, 1.0, 1.0, name.c_str(), true);
        const double with = estimate_stability(make_cloth_model(spec), method).stable_dt;
        spec.fabric->buckling = false;
        EXPECT_EQ(with, estimate_stability(make_cloth_model(spec), method).stable_dt) << name << " " << n;
      }
    }
  }
  // The stress run's scene 799 (drape bench stability), which diverged before the second analysis.
  // Density, stretch u and v, shear, bending u and v, stretch damping (a relaxation time of
  // 0.39 ms) and shear damping, no bending damping, buckling.
  ClothSpec damped = test::flat_sheet(16, 7, 0.941273, 0.738073);
  damped.fabric = Fabric{0.0341585, 53790.7, 4335.9, 3.92868, 2.30524e-7, 3.59914e-5, 1.68264, 0.00152461, 0.0, true};
  const double with = estimate_stability(make_cloth_model(damped), Method::rk4).stable_dt;
  damped.fabric->buckling = false;
  EXPECT_LT(with, 0.9 * estimate_stability(make_cloth_model(damped), Method::rk4).stable_dt);
}

}  // namespace
}  // namespace drape
