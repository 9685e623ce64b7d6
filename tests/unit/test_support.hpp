#pragma once
// Helpers shared by the core's tests.

#include <cstdint>
#include <cstring>
#include <vector>

#include "drape/core/scenes.hpp"
#include "drape/core/simulation.hpp"

namespace drape::test {

// FNV-1a over the bytes of every position and velocity: equal hashes mean bit-identical states.
inline std::uint64_t state_hash(const Simulation& sim) {
  std::uint64_t hash = 1469598103934665603ull;
  const auto mix = [&hash](const Field3& f) {
    for (Eigen::Index k = 0; k < f.size(); ++k) {
      std::uint64_t bits;
      std::memcpy(&bits, f.data() + k, sizeof bits);
      for (int b = 0; b < 8; ++b) {
        hash ^= (bits >> (8 * b)) & 0xffu;
        hash *= 1099511628211ull;
      }
    }
  };
  for (ClothId id : sim.cloth_ids()) {
    mix(sim.positions(id));
    mix(sim.velocities(id));
  }
  return hash;
}

// A golden hash of a scene run with a method: a change to the numerics that alters any bit of
// the result must update it deliberately.
struct Golden {
  Method method;
  std::uint64_t hash;
};

// Runs `frames` frames of `frame` seconds.
inline void run_frames(Simulation& sim, int frames, double frame) {
  for (int f = 0; f < frames; ++f) sim.advance(frame);
}

// Corners (m, in a 1 m lattice's plane) of two blocks joined by a neck 4 cm wide, thinner than the
// cells of a lattice of at most 16 cells across (6.25 cm or more): an outline that keeps its cells
// in two pieces.
inline std::vector<Eigen::Vector2d> necked_outline() {
  return {{0.1, 0.1}, {0.9, 0.1}, {0.9, 0.4}, {0.52, 0.4}, {0.52, 0.6}, {0.9, 0.6},
          {0.9, 0.9}, {0.1, 0.9}, {0.1, 0.6}, {0.48, 0.6}, {0.48, 0.4}, {0.1, 0.4}};
}

// A flat nx x ny lattice of width x height (m) in the xy plane from the origin, without gravity.
inline ClothSpec flat_sheet(int nx, int ny, double width, double height) {
  ClothSpec spec;
  spec.nx = nx;
  spec.ny = ny;
  spec.width = width;
  spec.height = height;
  spec.origin = Vec3::Zero();
  spec.forces.gravity = Vec3::Zero();
  return spec;
}

// A chain of two particles, 2 x 1: exactly one structural spring (no gravity by default).
inline ClothSpec two_particles(double rest_length, double stiffness, double damping, double mass) {
  ClothSpec spec;
  spec.nx = 2;
  spec.ny = 1;
  spec.width = rest_length;
  spec.height = rest_length;
  spec.origin = Vec3::Zero();
  spec.particle_mass = mass;
  spec.material.structural = {stiffness, damping};
  spec.forces.gravity = Vec3::Zero();
  return spec;
}

// The accuracy reference scene: an undamped n x n swinging cloth, perturbed by 1 mm, not
// sleeping, stepped with the given method at the given fixed step.
inline ClothId add_swinging_cloth(Simulation& sim, int n, Method method, double dt, double damping_ratio = 0.0) {
  const ClothId id = sim.add_cloth(scenes::swinging_cloth(n, 1e3, 1e-3, damping_ratio));
  scenes::perturb(sim, id, 1e-3);
  sim.set_sleep(SleepSettings{false});
  sim.set_stepping(fixed_step(method, dt));
  return id;
}

}  // namespace drape::test
