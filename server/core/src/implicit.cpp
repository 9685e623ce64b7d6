#include "implicit.hpp"

#include <algorithm>
#include <cmath>

#include "discrete_gradient.hpp"
#include "jacobian.hpp"

namespace drape::detail {
namespace {

// A factorisation is reused while each iteration shrinks |r| at least this much.
constexpr double kRefreshContraction = 0.25;
// An update that grows |r| is halved at most this many times.
constexpr int kMostHalvings = 4;
// The farthest an update moves a particle, in lattice spacings (the smaller of the two): a
// spring turned by a move of 0.2 of its length has turned by 11 degrees, where its linearised
// direction is off by 2 %; beyond that Newton's model of the forces is not to be trusted.
constexpr double kMostReachPerSpacing = 0.2;
// A step whose solution has the obstacles pulling held particles is solved again without them,
// at most this many times.
constexpr int kMostReleaseRounds = 3;

// One step's stage equation: w = w_hat + beta a(x_hat + beta w, w), its pins seen at `tau` into
// the step; `formula` is the method whose x' and v' follow from w (BDF2 without a usable last
// step is backward Euler).
struct Stage {
  Method formula;
  double beta;            // s
  double tau;             // s
  const Field3* x_start;  // the step's start, for the midpoint rule's discrete gradient
};

// Sets x_hat and w_hat for a step of h from (x, v) (implicit.hpp).
Stage set_up(Method method, double h, const StepHistory& history, const Field3& x, const Field3& v,
             ImplicitBuffers& b) {
  if (method == Method::bdf2 && history.h > 0.0 && h <= 2.0 * history.h) {
    const double s = h / history.h;
    const double a1 = (1.0 + s) * (1.0 + s) / (1.0 + 2.0 * s);
    const double a2 = s * s / (1.0 + 2.0 * s);
    const double g = (1.0 + s) / (1.0 + 2.0 * s);
    b.x_hat = a1 * x - a2 * history.x;
    b.w_hat = a1 * v - a2 * history.v;
    return {Method::bdf2, g * h, h, &x};
  }
  b.x_hat = x;
  b.w_hat = v;
  if (method == Method::implicit_midpoint) return {Method::implicit_midpoint, 0.5 * h, 0.5 * h, &x};
  return {Method::backward_euler, h, h, &x};
}

struct Residual {
  double defect = 0.0;  // m: beta max_p |r_p|, largest component of a free particle's
  double norm2 = 0.0;   // (m/s)^2: sum of |r_p|^2 over free particles
};

// r at the iterate b.w: the stage state, its accelerations, then r = w - w_hat - beta a; leaves
// -M r (the Newton system's right-hand side, zero for fixed particles) in b.rhs.
Residual residual(const StepContext& ctx, Workspace& ws, const Stage& stage, double t0) {
  ImplicitBuffers& b = ws.implicit;
  b.xs = b.x_hat + stage.beta * b.w;
  b.vs = b.w;
  place_pins(ctx, b.xs, b.vs, t0 + stage.tau);
  evaluate_accelerations(ctx, ws, b.xs, b.vs, b.a);
  if (stage.formula == Method::implicit_midpoint) add_discrete_gradient(ctx.model, *stage.x_start, b.xs, b.a);
  Residual out;
  double largest = 0.0;
  for (int p = 0; p < ctx.model.particle_count(); ++p) {
    const int u = b.system.unknown(p);
    if (u < 0) continue;  // absent
    if (b.fixed[p]) {
      for (int c = 0; c < 3; ++c) b.rhs[3 * u + c] = 0.0;
      continue;
    }
    const double mass = ctx.model.particle_mass(p);
    Vec3 r;
    for (int c = 0; c < 3; ++c) r[c] = b.w(p, c) - b.w_hat(p, c) - stage.beta * b.a(p, c);
    if (b.hold_of[p] >= 0) {  // the obstacle takes up the part along n: r on the plane
      ImplicitBuffers::Hold& hold = b.holds[b.hold_of[p]];
      hold.push = hold.normal.dot(r);
      r -= hold.push * hold.normal;
    }
    for (int c = 0; c < 3; ++c) {
      largest = std::max(largest, std::abs(r[c]));
      if (!std::isfinite(r[c])) largest = r[c];  // max() drops NaN
      out.norm2 += mass * r[c] * r[c];
      b.rhs[3 * u + c] = -mass * r[c];
    }
  }
  out.defect = stage.beta * largest;
  return out;
}

double seconds(const Clock* clock) { return clock ? clock->seconds() : 0.0; }

ImplicitOutcome converged_after(const StepContext& ctx, int iterations) {
  ctx.counters.newton_iterations += static_cast<std::uint64_t>(iterations);
  return ImplicitOutcome::converged;
}

// The first guess: the velocity at the stage's time tau, extrapolated along the last step's
// change, v + tau / h_prev (v - v_prev); without a last step, or for an iteration that need not
// converge, w_hat (v but for BDF2): the linearised step linearises about the step's start, where
// the extrapolated guess lets its error feed on itself (the stiff cloth at one step per frame
// then stretches by 190 % within 0.5 s). A held particle's part along its normal is the speed
// that keeps it on its plane (and stays so: updates have none).
void first_guess(const Stage& stage, const Field3& v, const StepHistory& history, const NewtonSettings& newton,
                 ImplicitBuffers& b) {
  b.w = b.w_hat;
  if (history.h > 0.0 && newton.must_converge) {
    if (stage.formula == Method::implicit_midpoint) {
      b.w = 0.5 * (v + history.v);
    } else {
      b.w = v + (stage.tau / history.h) * (v - history.v);
    }
  }
  for (const ImplicitBuffers::Hold& hold : b.holds) {
    const Vec3 w = b.w.row(hold.particle).transpose();
    b.w.row(hold.particle) += ((hold.speed - hold.normal.dot(w)) * hold.normal).transpose().array();
  }
}

// Fills A at the stage state b.xs and factors it, or preconditions it for conjugate gradients.
// For the factorisation, the exact A, or where it is indefinite the projected one (its update
// is then no wild jump along a direction of negative curvature); for conjugate gradients, the
// projected one. False if even the projected A does not factor.
bool prepare_matrix(const StepContext& ctx, ImplicitBuffers& b, const Stage& stage, LinearSolver solver) {
  const bool gradient = stage.formula == Method::implicit_midpoint;
  const auto assemble = [&](bool projected) {
    b.system.begin(b.fixed, ctx.model.mass);
    for (const ImplicitBuffers::Hold& hold : b.holds) b.system.hold(hold.particle, hold.normal);
    assemble_step_matrix(ctx.model, b.xs, stage.beta, gradient ? stage.x_start : nullptr, projected, b.system);
  };
  if (solver == LinearSolver::cg) {
    assemble(true);
    b.system.precondition();
    return true;
  }
  for (const bool projected : {false, true}) {
    assemble(projected);
    const bool factored = b.system.factor();
    ++ctx.counters.factorizations;
    if (factored && !b.system.indefinite()) return true;
  }
  return false;
}

// Newton's iteration on the stage equation (implicit.hpp), from first_guess() or, if `resume`,
// from the iterate in b.w.
ImplicitOutcome solve_stage(const StepContext& ctx, Workspace& ws, const Stage& stage, double t0, const Field3& v,
                            const StepHistory& history, const NewtonSettings& newton, bool resume) {
  ImplicitBuffers& b = ws.implicit;
  const int n = ctx.model.particle_count();
  if (!resume) first_guess(stage, v, history, newton, b);
  Residual now = residual(ctx, ws, stage, t0);
  bool refresh = true;
  for (int it = 0;; ++it) {
    if (!std::isfinite(now.defect) || !std::isfinite(now.norm2)) return ImplicitOutcome::non_finite;
    if (it > 0 && now.defect <= newton.tolerance) return converged_after(ctx, it);
    if (it == newton.iterations) {
      if (!newton.must_converge) return converged_after(ctx, it);
      ctx.counters.newton_iterations += static_cast<std::uint64_t>(it);
      return ImplicitOutcome::not_converged;
    }
    const double started = seconds(ctx.clock);
    if (refresh && !prepare_matrix(ctx, b, stage, newton.solver)) return ImplicitOutcome::not_converged;
    if (newton.solver == LinearSolver::cg) {  // now Newton's update
      ctx.counters.cg_iterations += static_cast<std::uint64_t>(b.system.solve_iteratively(b.rhs, newton.cg_tolerance));
    } else {
      b.system.solve(b.rhs);
    }
    ++ctx.counters.linear_solves;
    ctx.counters.linear_seconds += seconds(ctx.clock) - started;
    double largest = 0.0;  // m/s: the update's largest component
    for (int p = 0; p < n; ++p) {
      const int u = b.system.unknown(p);
      for (int c = 0; c < 3; ++c) {
        b.delta(p, c) = b.fixed[p] ? 0.0 : b.rhs[3 * u + c];
        if (!std::isfinite(b.delta(p, c))) return ImplicitOutcome::non_finite;
      }
      if (b.hold_of[p] >= 0) {  // exactly on the plane (the solve leaves round-off along n, or
                                // conjugate gradients their error)
        const Vec3& normal = b.holds[b.hold_of[p]].normal;
        const Vec3 d = b.delta.row(p).transpose();
        b.delta.row(p) -= (normal.dot(d) * normal).transpose().array();
      }
      for (int c = 0; c < 3; ++c) largest = std::max(largest, std::abs(b.delta(p, c)));
    }
    if (stage.beta * largest <= newton.tolerance) {  // the update moves no particle farther
      b.w += b.delta;
      return converged_after(ctx, it + 1);
    }
    b.w_last = b.w;
    // The update, shortened to the reach (a trust region), then halved while it grows |r|; an
    // iteration that need not converge takes it whole (the linearised step, implicit.hpp).
    const double reach = kMostReachPerSpacing * std::min(ctx.model.cell_u, ctx.model.cell_v);
    const bool guarded = newton.must_converge;
    double fraction = guarded && stage.beta * largest > reach ? reach / (stage.beta * largest) : 1.0;
    Residual next;
    for (int halving = 0;; ++halving) {
      b.w = b.w_last + fraction * b.delta;
      next = residual(ctx, ws, stage, t0);
      if (!guarded || next.norm2 <= now.norm2 || halving == kMostHalvings) break;
      fraction *= 0.5;
    }
    refresh = !(next.norm2 <= kRefreshContraction * kRefreshContraction * now.norm2);
    now = next;
  }
}

// Points each particle at its hold in b.holds (-1: none).
void index_holds(ImplicitBuffers& b) {
  std::fill(b.hold_of.begin(), b.hold_of.end(), -1);
  for (std::size_t k = 0; k < b.holds.size(); ++k) b.hold_of[b.holds[k].particle] = static_cast<int>(k);
}

// Lets go of the held particles the obstacle would have to pull onto its plane by more than the
// tolerance, beta n . r < -tol (its push beta n . r, m, is what the plane takes up of the stage
// equation); true if there were any, to be solved again without them.
bool release_pulled(ImplicitBuffers& b, double beta, double tolerance) {
  const auto pulled = [&](const ImplicitBuffers::Hold& hold) { return beta * hold.push < -tolerance; };
  if (std::none_of(b.holds.begin(), b.holds.end(), pulled)) return false;
  b.holds.erase(std::remove_if(b.holds.begin(), b.holds.end(), pulled), b.holds.end());
  index_holds(b);
  return true;
}

// The error control's estimate (implicit.hpp) of a solved step of h from (x, v) to (x', v') in
// ws.x_out / ws.v_out: the error, and the order q of its estimate.
struct LocalError {
  double error;
  int order;
};

LocalError local_error(const StepContext& ctx, const Workspace& ws, const Stage& stage, const Field3& x,
                       const Field3& v, double h, const StepHistory& history, double tol) {
  const ImplicitBuffers& b = ws.implicit;
  const Field3& x_new = ws.x_out;
  const Field3& v_new = ws.v_out;
  const bool first_order = stage.formula == Method::backward_euler || history.h <= 0.0;
  // e = c_v (v' - v) + c_prev (v - v_prev): backward Euler's (h / 2) (v' - v), or C v'' with
  // v'' = 2 ((v' - v) / h - (v - v_prev) / h_prev) / (h + h_prev).
  double c_v = 0.5 * h, c_prev = 0.0;
  if (!first_order) {
    const double h_prev = history.h;
    const double constant = stage.formula == Method::bdf2 ? stage.beta * h * (h + h_prev) / 6.0 : h * h * h / 12.0;
    const double twice_over_span = 2.0 / (h + h_prev);
    c_v = constant * twice_over_span / h;
    c_prev = -constant * twice_over_span / h_prev;
  }
  double sum = 0.0;
  int components = 0;
  for (int p = 0; p < ctx.model.particle_count(); ++p) {
    if (b.fixed[p] || b.hold_of[p] >= 0) continue;
    for (int c = 0; c < 3; ++c) {
      double e = c_v * (v_new(p, c) - v(p, c));
      if (!first_order) e += c_prev * (v(p, c) - history.v(p, c));
      const double scale = tol * (1.0 + std::max(std::abs(x(p, c)), std::abs(x_new(p, c))));
      sum += (e / scale) * (e / scale);
      ++components;
    }
  }
  return {std::sqrt(sum / std::max(1, components)), first_order ? 1 : 2};
}

// One step of h starting t0 into the step the pins' positions are at, `depth` halvings deep;
// (x, v) and the history change only if it converges and, with the error control, its error is
// within the tolerance or it can be halved no more (then too_coarse, or lowers h_next).
enum class Attempt { solved, too_coarse };

ImplicitOutcome one_step(Method method, const StepContext& ctx, Workspace& ws, Field3& x, Field3& v, double h,
                         double t0, int depth, const NewtonSettings& newton, StepHistory& history, Attempt& attempt,
                         double& h_next) {
  attempt = Attempt::solved;
  ImplicitBuffers& b = ws.implicit;
  const Stage stage = set_up(method, h, history, x, v, b);
  // A held particle ends the step on its plane, n . x' = d: with x' = x_hat + beta w (backward
  // Euler, BDF2) or x + h w (the midpoint rule, x_hat = x), n . w = (d - n . x_hat) / beta or / h.
  const double ahead = stage.formula == Method::implicit_midpoint ? h : stage.beta;  // s
  for (ImplicitBuffers::Hold& hold : b.holds) {
    const Vec3 x_hat = b.x_hat.row(hold.particle).transpose();
    hold.speed = (hold.offset - hold.normal.dot(x_hat)) / ahead;
  }
  // For the halves, should the error control reject the step (release rounds only remove holds).
  std::vector<ImplicitBuffers::Hold> holds_before;
  if (newton.step_tolerance > 0.0) holds_before = b.holds;
  for (int round = 0;; ++round) {
    const ImplicitOutcome outcome = solve_stage(ctx, ws, stage, t0, v, history, newton, round > 0);
    if (outcome != ImplicitOutcome::converged) return outcome;
    // An iteration that need not converge keeps its holds: its residual is its linearisation's
    // error, no measure of a pull.
    if (!newton.must_converge || round == kMostReleaseRounds || !release_pulled(b, stage.beta, newton.tolerance)) break;
  }
  if (stage.formula == Method::implicit_midpoint) {
    ws.x_out = x + h * b.w;
    ws.v_out = 2.0 * b.w - v;
  } else {
    ws.x_out = b.x_hat + stage.beta * b.w;
    ws.v_out = b.w;
  }
  if (newton.step_tolerance > 0.0) {
    const LocalError e = local_error(ctx, ws, stage, x, v, h, history, newton.step_tolerance);
    if (!std::isfinite(e.error)) return ImplicitOutcome::non_finite;
    if (e.error > 1.0 && depth < kMostRetryHalvings) {
      ++ctx.counters.rejected_steps;
      if (b.holds.size() != holds_before.size()) {  // a release round let go of some
        b.holds = holds_before;
        index_holds(b);
      }
      attempt = Attempt::too_coarse;
      return ImplicitOutcome::converged;
    }
    // BDF2 grows its step at most twofold (beyond that set_up() takes a backward Euler step).
    const double most_growth = method == Method::bdf2 ? 2.0 : 5.0;
    const double factor = e.error > 0.0 ? 0.9 * std::pow(e.error, -1.0 / (e.order + 1)) : most_growth;
    h_next = std::min(h_next, h * std::clamp(factor, 0.2, most_growth));
  }
  history.x = x;
  history.v = v;
  history.h = h;
  finish_step(ctx, ws, x, v, t0 + h);
  ctx.counters.integrated_particles += static_cast<std::uint64_t>(ctx.spans.free_count());
  ws.row_speeds_valid = false;  // the health check notes the speeds itself
  return ImplicitOutcome::converged;
}

// The step, and if it does not converge or its error is too large its two halves, recursively
// (implicit.hpp).
ImplicitOutcome step_in_parts(Method method, const StepContext& ctx, Workspace& ws, Field3& x, Field3& v, double h,
                              double t0, int depth, const NewtonSettings& newton, StepHistory& history,
                              double& h_next) {
  Attempt attempt = Attempt::solved;
  const ImplicitOutcome outcome = one_step(method, ctx, ws, x, v, h, t0, depth, newton, history, attempt, h_next);
  if (outcome == ImplicitOutcome::not_converged) ++ctx.counters.newton_failures;
  const bool halve = outcome == ImplicitOutcome::converged
                         ? attempt == Attempt::too_coarse
                         : outcome == ImplicitOutcome::not_converged && depth < kMostRetryHalvings;
  if (!halve) return outcome;
  for (int half = 0; half < 2; ++half) {
    const ImplicitOutcome part =
        step_in_parts(method, ctx, ws, x, v, 0.5 * h, t0 + half * 0.5 * h, depth + 1, newton, history, h_next);
    if (part != ImplicitOutcome::converged) return part;
  }
  // The error control proposes no step longer than a half of one whose iteration failed.
  if (outcome == ImplicitOutcome::not_converged && newton.step_tolerance > 0.0) h_next = std::min(h_next, 0.5 * h);
  return ImplicitOutcome::converged;
}

}  // namespace

ImplicitOutcome step_implicit(Method method, const StepContext& ctx, Workspace& ws, Field3& x, Field3& v, double h,
                              const NewtonSettings& newton, const std::vector<ContactPlane>& contacts,
                              StepHistory& history, double& h_next) {
  ImplicitBuffers& b = ws.implicit;
  const int n = ctx.model.particle_count();
  b.fixed.assign(n, 0);
  for (int p = 0; p < n; ++p) b.fixed[p] = !ctx.model.present(p);
  for (const Pin& pin : ctx.pins) b.fixed[pin.particle] = 1;
  b.holds.clear();
  b.hold_of.assign(n, -1);
  for (const ContactPlane& plane : contacts) {  // one plane each: the first
    const int p = plane.particle;
    if (p >= n || b.fixed[p] || b.hold_of[p] >= 0) continue;
    b.hold_of[p] = static_cast<int>(b.holds.size());
    b.holds.push_back({p, plane.normal, plane.offset, 0.0, 0.0});
  }
  // Kept to restore if the step fails, even in parts (a part that converged has moved them).
  b.start_x = x;
  b.start_v = v;
  const StepHistory before = history;
  const ImplicitOutcome outcome = step_in_parts(method, ctx, ws, x, v, h, 0.0, 0, newton, history, h_next);
  if (outcome != ImplicitOutcome::converged) {
    x = b.start_x;
    v = b.start_v;
    history = before;
  } else {
    ws.x_out = b.start_x;  // for the contacts, which follow each particle over the whole step
    ws.v_out = b.start_v;
  }
  return outcome;
}

}  // namespace drape::detail
