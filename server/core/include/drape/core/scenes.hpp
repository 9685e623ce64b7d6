#pragma once
// Scene builders shared by the command-line tool, the tests and the benchmarks.

#include "drape/core/cloth.hpp"
#include "drape/core/simulation.hpp"

namespace drape::scenes {

// The default scene of `drape run`: a 1 m x 1 m canvas cloth of n x n particles, vertical,
// hanging from its two top corners (particle mass 1e-3 kg), which sags and settles.
ClothSpec hanging_cloth(int n = 32);

// The reference scene for accuracy: a horizontal 1 m x 1 m cloth of n x n particles at y = 1 m,
// pinned at the two corners of its far edge, released at rest to swing down. Every spring type
// has stiffness k (N/m), particle mass m (kg) and damping c = damping_ratio * 2 sqrt(k m).
// Over its first 0.2 s the motion is smooth (no folds yet).
ClothSpec swinging_cloth(int n = 32, double stiffness = 1e3, double mass = 1e-3, double damping_ratio = 0.01);

// Lifts every free particle by a smooth out-of-plane bump of the given amplitude (m),
// amplitude * sin(pi i / (nx-1)) * sin(pi j / (ny-1)) along the cloth normal (a chain takes 1/2
// for its missing direction), which breaks the
// symmetry of a flat start. Pinned particles stay.
void perturb(Simulation& sim, ClothId id, double amplitude);

}  // namespace drape::scenes
