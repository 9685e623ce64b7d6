#pragma once
// The matrix of an implicit step's Newton iteration (implicit.hpp):
//   A = M - beta dF/dv - beta^2 dF/dx      (3n x 3n, LatticeSystem)
// at the stage state (x, v), F the cloth's forces (N) and M the diagonal of its particles' masses.

#include "drape/core/cloth.hpp"
#include "lattice_system.hpp"

namespace drape::detail {

// Fills `system` (begun: its fixed particles marked) with A for the model at positions x
// (n x 3, m) and step factor beta (s). Each force term adds its Jacobian:
// - a spring p -> q of weight w, d = x_q - x_p, L = |d|, n = d / L, tension T(L) (Hooke's law
//   or the buckling law, lattice_kernel.hpp) and damping c:
//     dF_p/dx_q = w (T'(L) n n^T + T / L (I - n n^T)),   dF_p/dv_q = w c n n^T,
//   as the pair block beta^2 w (T' n n^T + T / L (I - n n^T)) + beta w c n n^T. A compressed
//   spring (T < 0) makes its transverse term negative, and A may then be indefinite: it is kept
//   where A stays positive definite, because without it Newton's update is no descent direction
//   where a stiff cloth is compressed (its transverse stiffness there outweighs the masses) and
//   the iteration stalls; where it makes A indefinite, the iteration takes the projected A
//   (`projected` below), whose update is no jump along a direction of negative curvature. Left out is
//   the damping force's change with the spring's direction (zero at rest, non-symmetric): it
//   only slows convergence, the residual being exact.
// - a bending triple of weight w (linear): w (beta^2 K + beta c) B^T B with B = (1, -2, 1).
// - a wind triangle (aerodynamic) of weight w: its force c_a / 6 ((u - v_mean) . N) N / |N| on
//   each vertex changes with each vertex's velocity by -c_a / 18 N N^T / |N|: beta w c_a / 18
//   N N^T / |N| on every pair of its vertices. Its change with the triangle's shape is left out.
// - global damping and viscous wind: beta (c_d + c_w) share_p I on each particle.
// - the masses: m_p I.
// With discrete_gradient_start (the step's start positions), the springs' forces are the
// midpoint rule's discrete gradient (discrete_gradient.hpp) and their blocks its Jacobian, taken
// symmetric (a buckling spring's: the plain midpoint's).
// With `projected`, every spring's T' and T / L are clamped at zero: A is then positive
// definite, the Jacobian of a cloth whose compressed springs resist nothing. The iteration
// takes it where the exact A is indefinite (implicit.hpp).
void assemble_step_matrix(const ClothModel& model, const Field3& x, double beta, const Field3* discrete_gradient_start,
                          bool projected, LatticeSystem& system);

}  // namespace drape::detail
