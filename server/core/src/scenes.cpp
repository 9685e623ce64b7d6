#include "drape/core/scenes.hpp"

#include <cmath>

namespace drape::scenes {

ClothSpec hanging_cloth(int n) {
  ClothSpec spec;
  spec.nx = spec.ny = n;
  spec.width = spec.height = 1.0;
  spec.origin = {-0.5, 0.5, 0.0};
  spec.u_axis = {1.0, 0.0, 0.0};
  spec.v_axis = {0.0, 1.0, 0.0};
  spec.material = *material_preset("canvas");
  spec.forces.damping = 2e-4;
  spec.pins = PinPreset::top_corners;
  return spec;
}

ClothSpec swinging_cloth(int n, double stiffness, double mass, double damping_ratio) {
  ClothSpec spec;
  spec.nx = spec.ny = n;
  spec.width = spec.height = 1.0;
  spec.origin = {-0.5, 1.0, 0.5};
  spec.u_axis = {1.0, 0.0, 0.0};
  spec.v_axis = {0.0, 0.0, -1.0};  // rows run away from the viewer; the pinned edge is at z = -0.5
  spec.particle_mass = mass;
  const SpringCoefficients springs{stiffness, damping_ratio * 2.0 * std::sqrt(stiffness * mass)};
  spec.material = {springs, springs, springs};
  spec.pins = PinPreset::top_corners;
  return spec;
}

void perturb(Simulation& sim, ClothId id, double amplitude) {
  const ClothModel& m = sim.model(id);
  const ClothSpec& spec = sim.spec(id);
  const Vec3 normal = spec.u_axis.normalized().cross(spec.v_axis.normalized()).normalized();
  Field3 x = sim.positions(id);
  std::vector<bool> pinned(m.particle_count(), false);
  for (const Pin& pin : sim.pins(id)) pinned[pin.particle] = true;
  for (int j = 0; j < m.ny; ++j) {
    for (int i = 0; i < m.nx; ++i) {
      if (pinned[m.index(i, j)]) continue;
      // A chain (one row or column) gets the bump's middle value along its missing direction.
      const double u = m.nx > 1 ? static_cast<double>(i) / (m.nx - 1) : 0.5;
      const double v = m.ny > 1 ? static_cast<double>(j) / (m.ny - 1) : 0.5;
      const double bump = amplitude * std::sin(kPi * u) * std::sin(kPi * v);
      x.row(m.index(i, j)) += (bump * normal).transpose().array();
    }
  }
  sim.set_state(id, x, sim.velocities(id));
}

}  // namespace drape::scenes
