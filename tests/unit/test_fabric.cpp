// A fabric in physical units on the lattice: the membrane stiffnesses, the bending rigidity and
// the stable-step bound hold at every resolution, and bad fabrics are refused by name.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "drape/core/accelerations.hpp"
#include "drape/core/stability.hpp"
#include "gradient_check.hpp"
#include "measure.hpp"
#include "test_support.hpp"

namespace drape {
namespace {

// A flat W x H cloth in the xy plane without gravity, given as a fabric with distinct warp and
// weft stiffnesses.
ClothSpec fabric_cloth(int nx, int ny, double width = 1.0, double height = 0.6) {
  ClothSpec spec = test::flat_sheet(nx, ny, width, height);
  Fabric f;
  f.density = 0.15;
  f.stretch_u = 500.0;
  f.stretch_v = 800.0;
  f.shear = 20.0;
  f.bending_u = 3e-5;
  f.bending_v = 1e-5;
  f.stretch_damping = f.shear_damping = f.bending_damping = 0.0;
  spec.fabric = f;
  return spec;
}

// Forces (N) at the shape x, at rest: m_p a.
Field3 forces_at(const ClothModel& m, const Field3& x) {
  Field3 a;
  accelerations(m, x, Field3::Zero(x.rows(), 3), a);
  for (int p = 0; p < m.particle_count(); ++p) a.row(p) *= m.particle_mass(p);
  return a;
}

// A uniform strain of the membrane, e_uu = e (e_vv = 0): the free edge i = nx - 1 is pulled
// back by the tension C_uu e over the width s_v each of its interior particles stands for, and
// the edge j = ny - 1 by the lattice's coupling G e over s_u; at every resolution and cell shape.
TEST(Fabric, UniformStretchGivesTheMembraneStressAtEveryResolution) {
  const double strain = 1e-5;
  for (int n : {9, 17, 33, 65}) {
    const ClothSpec spec = fabric_cloth(n, n);
    const ClothModel m = make_cloth_model(spec);
    Field3 x = initial_positions(spec);
    x.col(0) *= 1.0 + strain;
    const Field3 f = forces_at(m, x);
    for (int j = 1; j + 1 < n; ++j) {
      const double tension = -f(m.index(n - 1, j), 0) / m.cell_v;  // N/m
      ASSERT_NEAR(tension, spec.fabric->stretch_u * strain, 1e-3 * spec.fabric->stretch_u * strain) << n << " " << j;
    }
    for (int i = 1; i + 1 < n; ++i) {
      const double coupling = -f(m.index(i, n - 1), 1) / m.cell_u;
      ASSERT_NEAR(coupling, spec.fabric->shear * strain, 1e-3 * spec.fabric->shear * strain) << n << " " << i;
    }
    // Along v: C_vv.
    x = initial_positions(spec);
    x.col(1) *= 1.0 + strain;
    const Field3 g = forces_at(m, x);
    for (int i = 1; i + 1 < n; ++i) {
      const double tension = -g(m.index(i, n - 1), 1) / m.cell_u;
      ASSERT_NEAR(tension, spec.fabric->stretch_v * strain, 1e-3 * spec.fabric->stretch_v * strain) << n << " " << i;
    }
  }
}

// A simple shear, x += gamma y: the edge j = ny - 1 is dragged back by the shear stress G gamma.
TEST(Fabric, SimpleShearGivesTheShearStressAtEveryResolution) {
  const double gamma = 1e-5;
  for (int n : {9, 33, 65}) {
    const ClothSpec spec = fabric_cloth(n, n);
    const ClothModel m = make_cloth_model(spec);
    Field3 x = initial_positions(spec);
    x.col(0) += gamma * x.col(1);
    const Field3 f = forces_at(m, x);
    for (int i = 1; i + 1 < n; ++i) {
      const double stress = -f(m.index(i, n - 1), 0) / m.cell_u;
      ASSERT_NEAR(stress, spec.fabric->shear * gamma, 1e-3 * spec.fabric->shear * gamma) << n << " " << i;
    }
  }
}

// The cloth bent along u to a cylinder of curvature kappa, its u lines on circles with every
// chord kept at the spacing s_u (the springs then stay at rest): the work that the forces do
// against a change of kappa, -sum_p F_p . dx_p/dkappa, is the bending moment times the area,
// B_u kappa W H, at every resolution and cell shape. The triples cover (nx - 2) cells of s_u
// along u (the lines along the edges v = 0 and v = H a strip of s_v / 2 each, the others one of
// s_v): 1 - 1/(nx - 1) of the area.
TEST(Fabric, ABentSheetsMomentIsItsBendingRigidity) {
  const double kappa = 2.0;  // 1/m
  for (const auto& [width, height] : {std::pair{1.0, 0.6}, std::pair{0.5, 1.0}}) {
    for (int n : {9, 17, 33, 65}) {
      const ClothSpec spec = fabric_cloth(n, n, width, height);
      const ClothModel m = make_cloth_model(spec);
      const Field3 flat = initial_positions(spec);
      // Particle (i, j) at the angle i phi of a circle of radius 1/k, phi = 2 asin(s_u k / 2).
      const auto bent = [&](double k) {
        Field3 x = flat;
        const double phi = 2.0 * std::asin(0.5 * m.cell_u * k);
        for (int j = 0; j < n; ++j) {
          for (int i = 0; i < n; ++i) {
            x(m.index(i, j), 0) = std::sin(i * phi) / k;
            x(m.index(i, j), 2) = (1.0 - std::cos(i * phi)) / k;
          }
        }
        return x;
      };
      const double dk = 1e-6 * kappa;
      const Field3 dx = (bent(kappa + dk) - bent(kappa - dk)) / (2.0 * dk);
      const double work = -(forces_at(m, bent(kappa)) * dx).sum();
      const double covered = 1.0 - 1.0 / (n - 1.0);
      const double expected = spec.fabric->bending_u * kappa * width * height * covered;
      EXPECT_NEAR(work, expected, 1e-6 * expected) << width << " x " << height << " at " << n;
    }
  }
}

// The bending forces are the gradient of the bending energy: F = -dE/dx by central differences
// at a random shape, boundary particles included, with damping adding -c dD/dt along the same
// stencil (checked through its velocity derivative).
TEST(Fabric, BendingForcesAreTheEnergysGradient) {
  ClothSpec spec = fabric_cloth(7, 6);
  spec.fabric->bending_damping = 2e-4;
  spec.fabric->stretch_damping = 0.5;
  const ClothModel m = make_cloth_model(spec);
  std::mt19937 rng(7);
  std::normal_distribution<double> jitter(0.0, 0.01);
  Field3 x = initial_positions(spec);
  for (int p = 0; p < x.rows(); ++p) {
    for (int c = 0; c < 3; ++c) x(p, c) += jitter(rng);
  }
  test::expect_forces_are_the_energys_gradient(m, x, 1e-6);
}

// The stable-step bound stays an upper bound of the finite cloth's highest frequency when
// bending dominates it (a stiff, light fabric at a fine spacing), and is tight within 15 %. The
// bound is the infinite lattice's; a lumped boundary, as stiff for its mass as the inside, lifts
// the finite cloth's top mode over it by less than 1e-4 (7e-6 at 9 x 9, 3e-5 at 5 x 5, shrinking
// as 1 / n^2), far inside the auto step's safety factor.
TEST(Fabric, StabilityBoundCoversBending) {
  for (bool cut : {false, true}) {
    for (double bending : {1e-6, 1e-3, 1e-1}) {
      ClothSpec spec = fabric_cloth(9, 9, 0.1, 0.1);
      spec.fabric->bending_u = bending;
      spec.fabric->bending_v = 0.5 * bending;
      if (cut) {  // a disc: its rim's shares of 1/4 to 3/4
        ClothShape disc;
        disc.kind = ShapeKind::disc;
        disc.radius = 0.048;
        spec.shape = disc;
        ASSERT_EQ(validate(spec), "");
      }
      const double exact = highest_mode(spec).omega;
      const StabilityEstimate estimate = estimate_stability(make_cloth_model(spec), Method::rk4);
      EXPECT_GE(estimate.omega_max, exact * (1.0 - 1e-4)) << bending << (cut ? " disc" : "");
      EXPECT_LE(estimate.omega_max, 1.15 * exact) << bending << (cut ? " disc" : "");
    }
  }
}

// The lattice's values: an inner particle's mass is a cell's, rho s_u s_v, an edge particle's
// half and a corner's a quarter, so that the cloth weighs rho W H; the springs along the edges
// weigh half; no flex springs; and a spring type marked as overridden keeps the per-spring
// material. The seed's per-spring cloth keeps a whole tile for every particle.
TEST(Fabric, MapsMassAndKeepsOverriddenSprings) {
  ClothSpec spec = fabric_cloth(21, 11, 1.0, 0.5);
  ClothModel m = make_cloth_model(spec);
  EXPECT_DOUBLE_EQ(m.mass, 0.15 * (1.0 / 20) * (0.5 / 10));
  EXPECT_TRUE(m.lumped);
  EXPECT_EQ(m.particle_mass(m.index(5, 5)), m.mass);
  EXPECT_EQ(m.particle_mass(m.index(5, 0)), 0.5 * m.mass);
  EXPECT_EQ(m.particle_mass(m.index(20, 5)), 0.5 * m.mass);
  EXPECT_EQ(m.particle_mass(m.index(20, 10)), 0.25 * m.mass);
  EXPECT_NEAR(detail::total_mass(m), 0.15 * 1.0 * 0.5, 1e-15);
  EXPECT_EQ(m.spring_weight(0, m.index(5, 0)), 0.5);  // along u on the edge v = 0
  EXPECT_EQ(m.spring_weight(0, m.index(5, 1)), 1.0);
  EXPECT_EQ(m.spring_weight(1, m.index(0, 5)), 0.5);    // along v on the edge u = 0
  EXPECT_EQ(m.spring_weight(2, m.index(0, 0)), 1.0);    // shear: whole in its cell
  EXPECT_EQ(m.bending_weight(0, m.index(3, 10)), 0.5);  // along u on the edge v = H
  EXPECT_EQ(m.bending_weight(1, m.index(20, 3)), 0.5);  // along v on the edge u = W
  EXPECT_EQ(m.bending_weight(1, m.index(19, 3)), 1.0);
  ClothSpec seed = spec;
  seed.fabric.reset();
  const ClothModel tiles = make_cloth_model(seed);
  EXPECT_FALSE(tiles.lumped);
  EXPECT_EQ(tiles.weights, nullptr);
  EXPECT_EQ(tiles.particle_mass(0), tiles.mass);
  for (const SpringFamily& family : m.springs) {
    if (family.type == SpringType::flex) {
      EXPECT_EQ(family.stiffness, 0.0);
    }
  }
  EXPECT_DOUBLE_EQ(m.bending[0].stiffness, 3e-5 * m.cell_v / std::pow(m.cell_u, 3));
  spec.material.flex = {7.0, 0.01};
  spec.overrides.flex = true;
  m = make_cloth_model(spec);
  for (const SpringFamily& family : m.springs) {
    if (family.type == SpringType::flex) {
      EXPECT_EQ(family.stiffness, 7.0);
    }
  }
}

// Every preset is a valid fabric on a square lattice at any resolution, with its source named;
// the seed's characters keep their order of bending length (canvas > knit > rubber > silk).
TEST(Fabric, PresetsAreValidAndKeepTheSeedsCharacters) {
  ASSERT_EQ(fabric_preset_names().size(), 10u);
  for (const std::string& name : fabric_preset_names()) {
    for (int n : {8, 32, 256}) {
      ClothSpec spec;
      spec.nx = spec.ny = n;
      spec.fabric = fabric_preset(name);
      EXPECT_EQ(validate(spec), "") << name << " at " << n;
    }
    EXPECT_FALSE(fabric_preset_source(name).empty()) << name;
  }
  EXPECT_FALSE(fabric_preset("velvet").has_value());
  EXPECT_EQ(fabric_preset_source("velvet"), "");
  const auto bending_length = [](const char* name) {
    const Fabric f = *fabric_preset(name);
    return std::cbrt(f.bending_u / (f.density * 9.81));
  };
  EXPECT_GT(bending_length("canvas"), bending_length("knit"));
  EXPECT_GT(bending_length("knit"), bending_length("rubber"));
  EXPECT_GT(bending_length("rubber"), bending_length("silk"));
}

TEST(Fabric, BadFabricsAreRefusedByName) {
  const auto error_of = [](auto change) {
    ClothSpec spec = fabric_cloth(9, 9);
    change(*spec.fabric);
    return validate(spec);
  };
  EXPECT_NE(error_of([](Fabric& f) { f.density = 0.0; }).find("fabric.density"), std::string::npos);
  EXPECT_NE(error_of([](Fabric& f) { f.density = -1.0; }).find("fabric.density"), std::string::npos);
  EXPECT_NE(error_of([](Fabric& f) { f.stretch_u = std::nan(""); }).find("fabric.stretch_u"), std::string::npos);
  EXPECT_NE(error_of([](Fabric& f) { f.stretch_v = -5.0; }).find("fabric.stretch_v"), std::string::npos);
  EXPECT_NE(error_of([](Fabric& f) { f.shear = 0.0; }).find("fabric.shear"), std::string::npos);
  // Shear stiffer than stretch leaves the structural springs nothing: refused, not clamped.
  EXPECT_NE(error_of([](Fabric& f) { f.shear = 600.0; }).find("fabric.stretch_u"), std::string::npos);
  EXPECT_NE(error_of([](Fabric& f) { f.bending_u = 0.0; }).find("fabric.bending_u"), std::string::npos);
  EXPECT_NE(error_of([](Fabric& f) { f.bending_v = INFINITY; }).find("fabric.bending_v"), std::string::npos);
  EXPECT_NE(error_of([](Fabric& f) { f.bending_damping = -1.0; }).find("fabric.bending_damping"), std::string::npos);
  EXPECT_NE(error_of([](Fabric& f) { f.shear_damping = 1.0, f.stretch_damping = 0.5; }).find("fabric.stretch_damping"),
            std::string::npos);
  ClothSpec chain = fabric_cloth(9, 1);
  EXPECT_NE(validate(chain).find("at least 2 x 2"), std::string::npos);
  EXPECT_EQ(validate(fabric_cloth(9, 9)), "");
}

}  // namespace
}  // namespace drape
