// The stability suite.
//
// 1. Bisection: for every method, spring stiffness k and particle mass m, the largest step h at
//    which an undamped, free 16 x 16 cloth (every spring type k, no gravity) keeps its energy
//    bounded, by the two criteria of stays_stable() below (energy growth of its highest mode,
//    and energy, strain and finiteness from a random start).
//    The result is compared with the core's estimate (which must never be above it and, the
//    suite checks, within 15 % of it) and with theory: omega_max h = 2 sqrt(2) for RK4 and 2 for
//    symplectic Euler and velocity Verlet, with omega_max the finite cloth's exact highest
//    frequency. Explicit Euler is unstable for undamped springs at every h: it is run at 1 % of
//    RK4's estimate and must be found unstable.
//    The implicit methods have no limit: in every cell backward Euler and BDF2 must pass the
//    same two criteria at every step from a frame (1/60 s) down to 1/64 of it. The midpoint rule
//    is run and reported alike, not checked: where omega_max h >> 1 its Newton iteration can
//    fail from the random start even on 1/16 of the step (the cloth is then reported diverged).
// 2. Random stress: stability_stress.cpp.

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "drape/core/scenes.hpp"
#include "drape/core/simulation.hpp"
#include "drape/core/stability.hpp"
#include "stability_stress.hpp"
#include "suites.hpp"

namespace drape::bench {
namespace {

constexpr int kBisectionCloth = 16;  // particles per side
constexpr double kFrame = 1.0 / 60.0;  // s

ClothSpec free_cloth(double k, double mass) {
  ClothSpec spec = scenes::swinging_cloth(kBisectionCloth, k, mass, 0.0);
  spec.self_collision = false;  // the suite measures the integrators, not contact
  spec.pins = PinPreset::none;
  spec.forces.gravity = Vec3::Zero();
  return spec;
}

double oscillation_energy(const Simulation& sim, ClothId id) {
  const Energy e = sim.energy(id);
  return e.kinetic + e.elastic;
}

// An undamped free cloth displaced from rest by `displacement` (n x 3, m), at rest, stepped with
// fixed steps h; only this suite's criteria decide (the core's own limits are lifted).
ClothId add_displaced_cloth(Simulation& sim, const ClothSpec& spec, const Field3& displacement, Method method,
                            double h) {
  sim.set_sleep(SleepSettings{false});
  sim.set_health_limits(HealthLimits::unlimited());
  const ClothId id = sim.add_cloth(spec);
  sim.set_state(id, sim.positions(id) + displacement, Field3::Zero(displacement.rows(), 3));
  Stepping stepping;
  stepping.method = method;
  stepping.dt = h;
  stepping.auto_dt = false;
  stepping.tolerance = 1e-1;  // dopri5: the loosest, so that the step stays at its cap h
  // Implicit methods: Newton's iteration solves to a millionth of the start's displacement (at
  // least 1e-12 m, the tightest allowed). A step's velocity error is up to tolerance / h: at
  // 1e-10 m on the highest mode's 1e-6 m start and h = 1/960 s that was 0.3 % of its speed each
  // step, and BDF2's energy grew 47 % in 100 steps; 1e-12 m on the random 7e-4 m start is below
  // what the iteration can resolve on the stiffest cloth.
  stepping.newton_tolerance = std::max(1e-12, 1e-6 * displacement.abs().maxCoeff());
  sim.set_stepping(stepping);
  return id;
}

// Whether `steps` steps of size h are stable, by two strict criteria:
//  - linear: started from the highest normal mode at an amplitude small enough to stay linear,
//    the energy's peak over the last tenth of the run (sampled every step) is at most 5 % above
//    its peak over the first tenth (a mode with amplification rho grows by rho^(1.6 steps); a
//    stable one oscillates or decays), and never exceeds 1000 times its start (a fast growth
//    saturates at a large amplitude within the first tenth). This sees even the slow growth
//    just beyond a limit;
//  - nonlinear: started from a random displacement of 1 % of the spacing (every mode), the
//    energy never exceeds 1000 times its start, no spring stretches by more than 100 % and
//    nothing becomes non-finite (a blown-up cloth can stay inside any position bound, and
//    can saturate at a large energy instead of growing on).
bool stays_stable(const ClothSpec& spec, const NormalMode& top, Method method, double h, int steps) {
  {
    Simulation sim;
    const ClothId id = add_displaced_cloth(sim, spec, 1e-5 * top.shape, method, h);
    const double start = oscillation_energy(sim, id);
    double early = 0.0, late = 0.0;
    for (int step = 0; step < steps; ++step) {  // every step: the mode's energy oscillates within a few
      sim.advance(h);
      if (sim.health(id).diverged) return false;  // an implicit step that never converged
      const double e = oscillation_energy(sim, id);
      // A fast instability saturates (nonlinearly) within the first tenth: caught against the start.
      if (!std::isfinite(e) || e > 1e3 * start) return false;
      if (step < steps / 10) early = std::max(early, e);
      if (step >= steps - steps / 10) late = std::max(late, e);
    }
    if (late > 1.05 * early) return false;
  }
  const int checks = 50;
  std::mt19937_64 rng(7);  // the same displacement for every run
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  Field3 noise(top.shape.rows(), 3);
  const double spacing = spec.width / (spec.nx - 1);
  for (Eigen::Index k = 0; k < noise.size(); ++k) noise.data()[k] = 0.01 * spacing * unit(rng);
  Simulation sim;
  const ClothId id = add_displaced_cloth(sim, spec, noise, method, h);
  const double start = oscillation_energy(sim, id);
  for (int c = 0; c < checks; ++c) {
    sim.advance(h * steps / checks);
    if (sim.health(id).diverged) return false;
    const double e = oscillation_energy(sim, id);
    if (!std::isfinite(e) || e > 1e3 * start || sim.max_strain(id) > 1.0) return false;
  }
  return true;
}

struct Bisection {
  double stable = 0.0;    // s, largest step found stable
  double unstable = 0.0;  // s, smallest step found unstable
};

// Brackets the limit from the estimate, then halves the bracket in log space to 0.5 %.
Bisection bisect(const ClothSpec& spec, const NormalMode& top, Method method, double estimate, int steps) {
  auto stable = [&](double h) { return stays_stable(spec, top, method, h, steps); };
  Bisection b{0.5 * estimate, 2.0 * estimate};
  while (!stable(b.stable) && b.stable > 1e-6 * estimate) b.unstable = b.stable, b.stable *= 0.5;
  while (stable(b.unstable) && b.unstable < 1e6 * estimate) b.stable = b.unstable, b.unstable *= 2;
  while (b.unstable / b.stable > 1.005) {
    const double mid = std::sqrt(b.stable * b.unstable);
    (stable(mid) ? b.stable : b.unstable) = mid;
  }
  return b;
}

double theory_constant(Method method) {
  return method == Method::rk4 ? 2.0 * std::sqrt(2.0) : 2.0;  // omega_max h at the limit
}

}  // namespace

SuiteResult stability_suite(const BenchOptions& o) {
  SuiteResult result;
  const std::vector<double> stiffnesses =
      o.quick ? std::vector<double>{1e1, 1e3, 1e6} : std::vector<double>{1e1, 1e2, 1e3, 1e4, 1e5, 1e6};
  const std::vector<double> masses =
      o.quick ? std::vector<double>{1e-4, 1e-1} : std::vector<double>{1e-4, 1e-3, 1e-2, 1e-1};
  const int steps = o.quick ? 1000 : 2000;
  const std::vector<Method> methods{Method::symplectic_euler, Method::velocity_verlet, Method::rk4, Method::dopri5};

  Table limits{
      "stability",
      "stability: largest stable step of an undamped free 16 x 16 cloth (bisected to 0.5 %) against the estimate",
      {{"method"},
       {"k_N_m", 3},
       {"mass_kg", 3},
       {"estimate_s", 4},
       {"bisected_s", 4},
       {"estimate_over_bisected", 4},
       {"omega_exact_h", 4},
       {"theory_omega_h", 4}}};
  // The highest mode: its shape is the same for every k and m of this geometry (every spring
  // type k), and its frequency scales as sqrt(k / m).
  const NormalMode unit_mode = highest_mode(free_cloth(1.0, 1.0));
  double worst_ratio_high = 0.0, worst_ratio_low = INFINITY;
  bool explicit_euler_always_unstable = true;
  const double plot_mass = masses[masses.size() / 2];
  Plot plot{"stability",
            "largest stable step, m = " + format_number(plot_mass, 2) + " kg (dashed: the core's estimate)",
            "spring stiffness k (N/m)", "largest stable step (s)"};
  std::map<Method, std::pair<Series, Series>> curves;
  for (Method method : methods) {
    curves[method] = {Series{std::string(method_name(method)) + " bisected"},
                      Series{std::string(method_name(method)) + " estimate", true, true}};
    curves[method].first.colour = curves[method].second.colour = static_cast<int>(method);
  }
  int cell = 0;
  for (double k : stiffnesses)
    for (double m : masses) {
      ++cell;
      const ClothSpec spec = free_cloth(k, m);
      const ClothModel model = make_cloth_model(spec);
      const double omega_exact = unit_mode.omega * std::sqrt(k / m);
      const NormalMode top{omega_exact, unit_mode.shape};
      for (Method method : methods) {
        progress(o, "stability: k = %g N/m, m = %g kg, %s (cell %d/%zu)", k, m,
                 std::string(method_name(method)).c_str(), cell, stiffnesses.size() * masses.size());
        const double estimate = estimate_stability(model, method).stable_dt;
        const Bisection b = bisect(spec, top, method, estimate, steps);
        const double ratio = estimate / b.stable;
        worst_ratio_high = std::max(worst_ratio_high, estimate / b.unstable);  // > 1: estimate above the limit
        worst_ratio_low = std::min(worst_ratio_low, ratio);
        limits.add({std::string(method_name(method)), k, m, estimate, b.stable, ratio, omega_exact * b.stable,
                    method == Method::dopri5 ? NAN : theory_constant(method)});
        if (m == plot_mass) {
          curves[method].first.x.push_back(k), curves[method].first.y.push_back(b.stable);
          curves[method].second.x.push_back(k), curves[method].second.y.push_back(estimate);
        }
      }
      const double tiny = 0.01 * estimate_stability(model, Method::rk4).stable_dt;
      explicit_euler_always_unstable =
          explicit_euler_always_unstable && !stays_stable(spec, top, Method::explicit_euler, tiny, steps);
    }
  for (auto& [method, pair] : curves) {
    plot.series.push_back(std::move(pair.first));
    plot.series.push_back(std::move(pair.second));
  }
  result.plots.push_back(std::move(plot));
  result.check("the estimate is never above the bisected limit", worst_ratio_high <= 1.0,
               "largest estimate / smallest unstable step " + format_number(worst_ratio_high, 4));
  result.check("the estimate is within 15 % of the bisected limit", worst_ratio_low >= 0.85,
               "smallest estimate / largest stable step " + format_number(worst_ratio_low, 4));
  result.check("explicit Euler is unstable for undamped springs even at 1 % of RK4's estimate",
               explicit_euler_always_unstable,
               explicit_euler_always_unstable ? "unstable in every cell" : "stable somewhere");

  // The implicit methods in every cell at every step from a frame down to 1/64 of it (fewer steps
  // than the explicit bisection: each is a Newton solve, and they are not near a limit).
  const std::vector<double> implicit_steps =
      o.quick ? std::vector<double>{kFrame, kFrame / 16.0}
              : std::vector<double>{kFrame, kFrame / 4.0, kFrame / 16.0, kFrame / 64.0};
  const int implicit_step_count = o.quick ? 100 : 200;
  Table unconditional{
      "stability_implicit",
      "stability: the implicit methods on the undamped free 16 x 16 cloth at steps from 1/60 s down to 1/" +
          std::to_string(static_cast<int>(std::lround(kFrame / implicit_steps.back())) * 60) + " s",
      {{"method"}, {"k_N_m", 3}, {"mass_kg", 3}, {"steps_tried"}, {"steps_stable"}, {"largest_unstable_s", 4}}};
  // Unstable method-cells: backward Euler and BDF2 (a check), the midpoint rule (reported).
  int damped_failures = 0, midpoint_failures = 0;
  std::string first_damped_failure, first_midpoint_failure;
  cell = 0;
  for (double k : stiffnesses)
    for (double m : masses) {
      ++cell;
      const ClothSpec spec = free_cloth(k, m);
      const NormalMode top{unit_mode.omega * std::sqrt(k / m), unit_mode.shape};
      for (Method method : {Method::backward_euler, Method::bdf2, Method::implicit_midpoint}) {
        progress(o, "stability: k = %g N/m, m = %g kg, %s (cell %d/%zu)", k, m,
                 std::string(method_name(method)).c_str(), cell, stiffnesses.size() * masses.size());
        int stable = 0;
        double largest_unstable = NAN;
        for (double h : implicit_steps) {
          if (stays_stable(spec, top, method, h, implicit_step_count)) {
            ++stable;
          } else if (!(largest_unstable >= h)) {
            largest_unstable = h;
          }
        }
        if (stable < static_cast<int>(implicit_steps.size())) {
          const bool midpoint = method == Method::implicit_midpoint;
          if ((midpoint ? midpoint_failures : damped_failures)++ == 0)
            (midpoint ? first_midpoint_failure : first_damped_failure) =
                std::string(method_name(method)) + " at k = " + format_number(k, 3) +
                " N/m, m = " + format_number(m, 3) + " kg, h = " + format_number(largest_unstable, 4) + " s";
        }
        unconditional.add({std::string(method_name(method)), k, m, static_cast<long>(implicit_steps.size()),
                           static_cast<long>(stable), largest_unstable});
      }
    }
  const std::size_t damped_cells = 2 * stiffnesses.size() * masses.size();
  result.check("backward Euler and BDF2 are stable at every step up to a frame in every cell", damped_failures == 0,
               damped_failures == 0
                   ? std::to_string(damped_cells) + " method-cells stable at every step"
                   : std::to_string(damped_failures) + " unstable (first: " + first_damped_failure + ")");

  result.figures["estimate_over_bisected_min"] = worst_ratio_low;
  result.figures["implicit_midpoint_unstable_cells"] = midpoint_failures;
  result.figures["estimate_over_unstable_max"] = worst_ratio_high;
  result.tables.push_back(std::move(limits));
  result.tables.push_back(std::move(unconditional));
  stability_stress(o, result);
  return result;
}

}  // namespace drape::bench
