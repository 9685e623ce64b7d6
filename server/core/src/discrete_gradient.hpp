#pragma once
// The implicit midpoint rule's spring forces as a discrete gradient (Gonzalez 1996, "Time
// integration and discrete Hamiltonian systems"; Simo and Tarnow 1992), so that a step conserves
// the springs' energy exactly, and the rule stays stable at any step on a stiff cloth.
//
// The plain rule evaluates a spring's force at the midpoint, where d_m = (d0 + d1) / 2 for the
// spring's vector d = x_q - x_p at the step's start (d0) and end (d1): f_p = (T(|d_m|) / |d_m|) d_m.
// Over a step whose springs turn, the work of that force differs from the energy's change, and
// with omega h >> 1 the difference feeds the stiff modes until they blow up. The discrete
// gradient of V(L) = V(sqrt(2 q)), q = |d|^2 / 2, takes instead
//   f_p = s d_m,  s = (V(L1) - V(L0)) / (q1 - q0),
// whose work over the step, f . (d1 - d0) = s (q1 - q0), is exactly V(L1) - V(L0). For Hooke's
// law s = k (1 - L0_rest / L_mean) with L_mean = (L0 + L1) / 2: the midpoint force with the mean
// length in place of the midpoint's. A buckling spring takes the energy difference itself
// (spring_energy), or T(L_mean) / L_mean where L1 and L0 are too close for it to be accurate.
// Every other force is linear in the positions (bending, gravity), for which the midpoint is
// already exact, or dissipative (damping, wind), and stays at the midpoint.

#include "drape/core/cloth.hpp"

namespace drape::detail {

// Adds to the accelerations a (n x 3, m/s^2, the force kernel's at the midpoint x_mid) the
// difference between each spring's discrete-gradient force and its midpoint force, divided by the
// particles' masses; x_start (n x 3) are the positions at the step's start. Pinned and absent
// particles' rows are changed too; their accelerations are never used.
void add_discrete_gradient(const ClothModel& model, const Field3& x_start, const Field3& x_mid, Field3& a);

}  // namespace drape::detail
