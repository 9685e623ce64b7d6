// Parameter validation: every bad value gets a readable reason.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "drape/core/scenes.hpp"
#include "drape/core/simulation.hpp"

namespace drape {
namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

TEST(Validation, DefaultsAndPresetsAreValid) {
  EXPECT_EQ(validate(ClothSpec{}), "");
  EXPECT_EQ(validate(scenes::hanging_cloth()), "");
  EXPECT_EQ(validate(Obstacle{}), "");
  EXPECT_EQ(validate(Stepping{}), "");
  for (const std::string& name : material_preset_names()) EXPECT_EQ(validate(*material_preset(name)), "") << name;
  EXPECT_FALSE(material_preset("denim").has_value());
}

TEST(Validation, BadClothValuesAreRejectedWithAReason) {
  const auto reason = [](auto change) {
    ClothSpec spec;
    change(spec);
    return validate(spec, 10000);
  };
  EXPECT_NE(reason([](ClothSpec& s) { s.material.structural.stiffness = 0.0; }).find("structural stiffness"),
            std::string::npos);
  EXPECT_NE(reason([](ClothSpec& s) { s.material.shear.stiffness = -5.0; }).find("shear stiffness"), std::string::npos);
  EXPECT_NE(reason([](ClothSpec& s) { s.material.flex.damping = kNaN; }).find("flex damping"), std::string::npos);
  EXPECT_NE(reason([](ClothSpec& s) { s.particle_mass = -1.0; }).find("particle_mass"), std::string::npos);
  EXPECT_NE(reason([](ClothSpec& s) { s.particle_mass = kInf; }).find("particle_mass"), std::string::npos);
  EXPECT_NE(reason([](ClothSpec& s) { s.width = kNaN; }).find("width"), std::string::npos);
  EXPECT_NE(reason([](ClothSpec& s) {
              s.nx = 1;
              s.ny = 1;
            }).find("at least 2"),
            std::string::npos);
  EXPECT_NE(reason([](ClothSpec& s) {
              s.nx = 200;
              s.ny = 200;
            }).find("over the limit of 10000"),
            std::string::npos);
  EXPECT_NE(reason([](ClothSpec& s) { s.v_axis = s.u_axis; }).find("parallel"), std::string::npos);
  EXPECT_NE(reason([](ClothSpec& s) { s.forces.gravity.x() = kInf; }).find("gravity"), std::string::npos);
  EXPECT_NE(reason([](ClothSpec& s) { s.forces.wind.coefficient = -1.0; }).find("wind coefficient"), std::string::npos);
}

TEST(Validation, BadObstaclesAndSteppingAreRejected) {
  Obstacle sphere;
  sphere.radius = 0.0;
  EXPECT_NE(validate(sphere).find("radius"), std::string::npos);
  Obstacle friction;
  friction.contact.kinetic_friction = 0.9;
  friction.contact.static_friction = 0.5;
  EXPECT_NE(validate(friction).find("friction"), std::string::npos);
  Obstacle plane;
  plane.shape = ObstacleShape::plane;
  plane.normal = {0.0, 2.0, 0.0};
  EXPECT_NE(validate(plane).find("unit vector"), std::string::npos);
  Obstacle spinning;
  spinning.angular_velocity = {0.0, std::nan(""), 0.0};
  EXPECT_NE(validate(spinning).find("angular_velocity"), std::string::npos);
  spinning.angular_velocity = {0.0, 2e4, 0.0};
  EXPECT_NE(validate(spinning).find("angular_velocity"), std::string::npos);
  Obstacle box;
  box.shape = ObstacleShape::box;
  box.rotation = 2.0 * Mat3::Identity();
  EXPECT_NE(validate(box).find("rotation"), std::string::npos);
  Stepping stepping;
  stepping.dt = 0.0;
  EXPECT_NE(validate(stepping).find("dt"), std::string::npos);
  stepping.dt = 1e-3;
  stepping.safety = 1.5;
  EXPECT_NE(validate(stepping).find("safety"), std::string::npos);
}

TEST(Validation, NamesRoundTrip) {
  for (Method m : all_methods()) EXPECT_EQ(parse_method(method_name(m)), m);
  EXPECT_FALSE(parse_method("leapfrog").has_value());
  for (WindModel w : {WindModel::none, WindModel::viscous, WindModel::aerodynamic}) {
    EXPECT_EQ(parse_wind_model(wind_model_name(w)), w);
  }
  for (PinPreset p : {PinPreset::none, PinPreset::top_corners, PinPreset::top_edge, PinPreset::nail}) {
    EXPECT_EQ(parse_pin_preset(pin_preset_name(p)), p);
  }
  for (ObstacleShape s : {ObstacleShape::sphere, ObstacleShape::box, ObstacleShape::plane}) {
    EXPECT_EQ(parse_obstacle_shape(obstacle_shape_name(s)), s);
  }
}

}  // namespace
}  // namespace drape

namespace drape {
namespace {

TEST(Lattice, ParticlesPerMetreSetsTheCounts) {
  ClothSpec spec;
  spec.width = 2.0;
  spec.height = 0.5;
  spec.particles_per_metre = 20.0;
  const ClothSpec resolved = resolve_lattice(spec);
  EXPECT_EQ(resolved.nx, 41);
  EXPECT_EQ(resolved.ny, 11);
  const ClothModel m = make_cloth_model(spec);
  EXPECT_DOUBLE_EQ(m.cell_u, 0.05);
  EXPECT_DOUBLE_EQ(m.cell_v, 0.05);
  Simulation sim;
  const ClothId id = sim.add_cloth(spec);
  EXPECT_EQ(sim.model(id).particle_count(), 41 * 11);
  EXPECT_EQ(sim.spec(id).nx, 41);
  spec.particles_per_metre = -1.0;
  EXPECT_NE(validate(spec).find("particles_per_metre"), std::string::npos);
}

TEST(Lattice, ArealDensitySetsTheParticleMass) {
  ClothSpec spec;
  spec.width = 1.0;
  spec.height = 2.0;
  spec.nx = 10;
  spec.ny = 20;
  spec.areal_density = 0.2;  // kg/m^2: 0.4 kg over 200 particles
  EXPECT_DOUBLE_EQ(make_cloth_model(spec).mass, 0.002);
}

TEST(Lattice, FixedSubstepsOverrideDt) {
  Simulation sim;
  const ClothId id = sim.add_cloth(ClothSpec{});
  Stepping stepping;
  stepping.substeps = 7;
  sim.set_stepping(stepping);
  EXPECT_EQ(sim.substeps_for(id, 1.0 / 60.0), 7);
  EXPECT_EQ(sim.advance(1.0 / 60.0).substeps, 7);
}

}  // namespace
}  // namespace drape
