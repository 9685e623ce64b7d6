#pragma once
// The implicit methods: backward Euler, BDF2 and the implicit midpoint rule.
//
// Each step of each method comes down to one stage equation in an unknown velocity w (n x 3):
//   w = w_hat + beta a(x_hat + beta w, w),
// with a the force kernel's accelerations (lattice_kernel.hpp, every force term of the cloth),
// and beta, x_hat, w_hat and the new state (x', v') by the method, for a step from (x, v) of h:
//   backward Euler     beta = h,      x_hat = x,  w_hat = v;  x' = x_hat + beta w,  v' = w
//   implicit midpoint  beta = h / 2,  x_hat = x,  w_hat = v;  x' = x + h w,  v' = 2 w - v
//       (w is the midpoint velocity v_m = (v + v') / 2, and x_hat + beta w the midpoint x_m);
//       its springs' forces are the discrete gradient of their energy between x and x'
//       (discrete_gradient.hpp), so that an undamped step keeps the energy exactly
//   BDF2               beta = g h,  x_hat = a1 x - a2 x_prev,  w_hat = a1 v - a2 v_prev;
//                      x' = x_hat + beta w,  v' = w,
//       with s = h / h_prev (h_prev the last step's size), a1 = (1 + s)^2 / (1 + 2 s),
//       a2 = s^2 / (1 + 2 s), g = (1 + s) / (1 + 2 s) (variable-step BDF2; 4/3, 1/3 and 2/3
//       for equal steps). Without a last step, or after one more than twice shorter (where
//       variable-step BDF2 loses its stability), the step is a backward Euler step.
// Pinned particles are not unknowns: the forces see them on their prescribed paths at the
// stage's time (h, or h / 2 for the midpoint rule).
//
// Obstacles act inside the step, as constraints (Baraff and Witkin 1998): a particle held on a
// contact plane n . x' = d (ContactPlane: one the last step's contacts pushed, or one the step
// itself put inside an obstacle, Simulation::World::step_implicit) is an unknown only within
// the plane. Its w has the part along n that puts x' on the plane, the residual r its part in
// the plane (the obstacle's reaction takes up the rest), and A becomes S A S + m n n^T with
// S = I - n n^T at it (LatticeSystem::hold). A solution in which an obstacle pulls a held
// particle (beta n . r < -tol before the projection) lets go of it and is solved again, up to
// kMostReleaseRounds times. The contact pass after the step still gives friction, restitution
// and anything new.
//
// Newton's method solves the equation for the residual r(w) = w - w_hat - beta a(x_hat + beta w, w)
// (m/s): multiplied by the masses M, its Jacobian is A = M - beta dF/dv - beta^2 dF/dx
// (jacobian.hpp), and each iteration solves A delta = -M r (lattice_system.hpp). After at least
// one update it stops when every free particle's position defect beta |r_p| (m, largest
// component) is at most the tolerance (the stage equation then holds to within the tolerance, as
// a position), or when an update moves no free particle by more than it, beta |delta_p| <= tol
// (the update is taken). The first guess is never taken as it is: its defect is about
// beta^2 |a|, below 1e-6 m for any step under 0.3 ms, and a cloth at rest in such steps would
// never start to fall (its velocity error, up to tol / beta a step, adds up over the steps).
// The second is needed on stiff cloth at large steps: there beta |r_p| cannot fall below its
// round-off, about (beta^2 k / m) eps |x| (1e-9 m at k = 1e6 N/m, m = 1e-4 kg, h = 1/60 s),
// while the update, the distance to the linearised equation's solution, reaches 1e-16 m. The
// iteration starts from the velocity at the stage's time extrapolated along the last step, or,
// for the midpoint rule, from the last step's midpoint velocity (v + v_prev) / 2: its stiff
// modes ring undamped, v flipping sign from step to step, and only that guess follows them.
// A is the exact Jacobian where that is positive definite, and the projected one (jacobian.hpp)
// where its factorisation has a negative pivot: there the exact update jumps along directions
// of negative curvature, by metres in a 1 ms step of a silk cloth pressed against a box.
// Conjugate gradients (LinearSolver::cg) need a positive definite A and cannot tell an
// indefinite one: they always take the projected A, and stop at a relative residual, so that
// each update solves the linearised equation only approximately (an inexact Newton iteration,
// which converges linearly to the same solution, at a rate bounded by cg_tolerance and by how
// far the projected, possibly reused A is from the exact Jacobian).
// A is refactored at the first iteration and after any iteration that shrank |r| (the norm
// |r|^2 = sum_p m_p |r_p|^2 over free particles) by less than kRefreshContraction; otherwise the
// last factorisation is reused (the simplified Newton iteration: the same solution, each
// iteration cheaper). With the exact A, Newton's update is a descent direction for |r|^2
// (d/ds |r(w + s delta)|^2 = -2 |r|^2 at s = 0), so an update that grows |r| is halved, up to
// kMostHalvings times. Before that, an update that would move a particle farther than
// kMostReachPerSpacing lattice spacings (beta |delta_p|, largest component) is shortened to
// that reach, a trust region for the linearised springs' directions: on the stiff reference
// cloth at one step per frame it saves 10-50 % of backward Euler's and BDF2's work and most
// of their halved steps (a compressed spring's negative transverse stiffness makes A nearly
// singular, and the full update then flings particles by tens of centimetres).
// An iteration that need not converge (NewtonSettings::must_converge off) starts from w_hat,
// takes each update whole, and its iterate after the last iteration as the solution, keeping
// every hold (no release rounds): with one iteration, a linearised backward Euler step like
// Baraff and Witkin's (1998) that production cloth solvers take, one linear solve per step
// (and one more per contact round, Simulation::World::step_implicit, when the step put a
// particle inside an obstacle), exact for linear forces and otherwise off by the
// linearisation's error (which the trust region and halving would only make larger). Its
// forces and A are taken at x_hat + beta w_hat (backward Euler: the explicit predictor
// x + h v), where Baraff and Witkin take them at x and add the h^2 dF/dx v term; the two agree
// to first order in h.

#include "drape/core/integrator.hpp"
#include "stepper.hpp"

namespace drape::detail {

// The state before a cloth's last step and that step's size, for BDF2 (h = 0: none).
struct StepHistory {
  Field3 x, v;  // (n x 3)
  double h = 0.0;
};

struct NewtonSettings {
  double tolerance = 1e-6;  // m
  int iterations = 20;
  bool must_converge = true;  // false: the iterate after `iterations` is taken (Stepping)
  LinearSolver solver = LinearSolver::cholesky;
  double cg_tolerance = 1e-3;  // relative residual of a cg solve
  double step_tolerance = 0.0;  // > 0: the local error allowed per step (the error control below)
};

// An obstacle's contact plane a particle is held on over a step: n . x' = offset at its end.
struct ContactPlane {
  int particle;
  Vec3 normal;    // unit, outward
  double offset;  // m
};

enum class ImplicitOutcome {
  converged,
  not_converged,  // Newton's iteration did not reach the tolerance, even on 1/16 of the step
  non_finite,
};

// How many times a step is halved before it is declared not converged: 2^4 = 16 parts.
constexpr int kMostRetryHalvings = 4;

// The error control (NewtonSettings::step_tolerance > 0; Stepping::auto_dt). Each solved step's
// local position error is estimated from the velocities' divided differences, with no force
// evaluation of its own (h_prev and v_prev the last step's size and start velocity):
//   backward Euler     e = h^2 / 2 x''                  ~ (h / 2) (v' - v)
//   BDF2               e = g h^2 (h + h_prev) / 6 x'''  (equal steps: 2/9 h^3 x''')
//   implicit midpoint  e = h^3 / 12 x'''
// with x''' = v'' ~ 2 ((v' - v) / h - (v - v_prev) / h_prev) / (h + h_prev): the leading term
// of each method's local error (BDF2: of the derivative of the quadratic through its three
// points; the midpoint rule: its constant on a linear system). A step without a last step to
// difference is judged as backward Euler's: BDF2's then is one, and for the midpoint rule, whose
// velocities within a step lie on a line, it is the stricter estimate. The error is
// the RMS over the free particles' components of e / (tol (1 + max(|x|, |x'|))), the norm of
// dopri5's restricted to the positions; particles held on an obstacle's plane during the step are
// left out (their velocity's jump at the contact is no error of the integration). A step with
// error > 1 is counted (WorkCounters::rejected_steps) and taken again as two halves, down to
// 1/16 of h, where it is accepted whatever its error (the halves start from the step's holds).
// Each accepted step proposes the next step size h 0.9 error^(-1 / (q + 1)), within [0.2 h, 5 h]
// (BDF2: [0.2 h, 2 h], beyond which it would step as backward Euler), q the estimate's order (1
// for backward Euler's, 2 otherwise), and a step whose Newton iteration failed (taken in halves)
// at most half of itself.

// Advances (x, v) by h with an implicit method. A step whose iteration does not converge is
// counted (WorkCounters::newton_failures) and taken again as two halves, each of which may be
// halved again, down to 1/16 of h; if even that fails, (x, v) and the history are left as they
// were before the step. Otherwise the state before the whole step is left in ws.x_out / ws.v_out,
// as after an explicit step, and, with the error control, h_next is the smallest next step any
// of its accepted parts proposed (untouched without it).
ImplicitOutcome step_implicit(Method method, const StepContext& ctx, Workspace& ws, Field3& x, Field3& v, double h,
                              const NewtonSettings& newton, const std::vector<ContactPlane>& contacts,
                              StepHistory& history, double& h_next);

}  // namespace drape::detail
