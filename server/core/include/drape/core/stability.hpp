#pragma once
// Estimates of the largest stable time step of a cloth.
//
// Linearised about its rest state, the lattice obeys M x'' = -K x - C x' with M = m I. On the
// infinite lattice a Fourier mode exp(i theta . (i, j)) decouples into 3x3 blocks
//   K(theta) = sum_f k_f n_f n_f^T 2 (1 - cos(theta . d_f)) + tension terms,
// and the finite cloth's spectrum lies inside the infinite lattice's (removing springs and
// pinning particles only lowers eigenvalues), so max_theta lambda_max(K(theta)) / m bounds
// omega_max^2 from above. For each sampled mode we take omega^2 = lambda / m and its damping
// rate gamma = (e^T C(theta) e) / m + (c_d + c_w) / m, and find the largest h for which the
// method's amplification matrix on x'' = -omega^2 x - gamma x' has spectral radius <= 1.
// Undamped, this reproduces the textbook limits omega h <= 2 sqrt(2) (RK4) and omega h < 2
// (symplectic Euler, velocity Verlet); explicit Euler is then unstable for every h > 0.

#include "drape/core/cloth.hpp"
#include "drape/core/integrator.hpp"

namespace drape {

struct StabilityEstimate {
  double omega_max = 0.0;  // rad/s, bound on the highest natural frequency
  double gamma_max = 0.0;  // 1/s, damping rate of the stiffest mode
  double stable_dt = 0.0;  // s, 0 if the method is unstable for every step (explicit Euler, undamped),
                           // +infinity if it is stable for every step (the implicit methods)
};

// How much stiffer, and faster damped, a deformed cloth is than its rest lattice: with e_s the
// unit direction of each spring s at a particle, the largest eigenvalue over particles of
// sum_s k_s e_s e_s^T in the current shape over the same in the rest shape (`stiffness`), and
// likewise with the damping coefficients c_s (`damping`); at least 1. The rest-lattice analysis
// above assumes the structural springs at a particle orthogonal; a shear that folds them onto
// one direction (easy when shear springs are far softer than structural ones) doubles both,
// and a step stable at rest is then unstable. The stiffness matrix is a matrix-weighted graph
// Laplacian, so lambda_max(K) <= 2 max_i lambda_max(sum_s k_s e_s e_s^T) (equality for a flat
// lattice of structural springs), and likewise for the damping matrix: the ratios measure how
// far a shape can raise the top of the spectrum above the rest lattice's. The estimate scales
// every spring's k and c by them.
struct Alignment {
  double stiffness = 1.0;
  double damping = 1.0;
};

// strain: the largest current spring strain (L - L0) / L0 >= 0, which adds the tension
// (geometric) stiffness k * strain / (1 + strain) across each spring; alignment: see above.
StabilityEstimate estimate_stability(const ClothModel& model, Method method, double strain = 0.0,
                                     Alignment alignment = {});

// The highest normal mode of the finite cloth at rest, exactly: from the dense stiffness matrix
// K = -M da/dx (3n x 3n, built by central differences of the force function; M the diagonal of
// the particles' masses), the largest omega^2 of K y = omega^2 M y (omega in rad/s) and its y
// (n x 3, unit norm).
// O(n^3): for cloths of a few hundred particles (tests, benchmarks).
struct NormalMode {
  double omega = 0.0;  // rad/s
  Field3 shape;        // (n x 3) displacement per particle, Frobenius norm 1
};
NormalMode highest_mode(const ClothSpec& spec);

// Spectral radius of one step of size h of the method on x'' = -omega^2 x - gamma x'.
double amplification(Method method, double omega, double gamma, double h);

}  // namespace drape
