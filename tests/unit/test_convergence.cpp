// Observed global order of convergence on a cloth, by step halving.
//
// The reference scene swings a 16 x 16 cloth from two pins for 0.2 s from a slightly perturbed
// flat start, before any fold forms. For steps h, h/2, h/4, ... the differences
// d_k = max |x_{h_k} - x_{h_{k+1}}| behave like C h_k^p, so the slope of log d against log h is
// the observed order p. The springs are undamped, and (for the methods whose treatment of
// velocity-dependent forces matters) damped at 10 % of critical.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "drape/core/scenes.hpp"
#include "test_support.hpp"

namespace drape {
namespace {

constexpr double kHorizon = 0.2;  // s

Field3 final_positions(Method method, double dt, double damping_ratio) {
  Simulation sim;
  const ClothId id = test::add_swinging_cloth(sim, 16, method, dt, damping_ratio);
  if (is_implicit(method)) {  // Newton's iteration far below the differences measured
    Stepping stepping = sim.stepping();
    stepping.newton_tolerance = 1e-12;
    sim.set_stepping(stepping);
  }
  const int frames = 20;
  test::run_frames(sim, frames, kHorizon / frames);
  EXPECT_FALSE(sim.health(id).diverged) << method_name(method) << " at dt " << dt;
  return sim.positions(id);
}

// Least-squares slope of log2(d_k) against log2(h_k).
double observed_order(Method method, double coarsest_dt, int levels, double damping_ratio = 0.0) {
  std::vector<Field3> runs;
  for (int k = 0; k <= levels; ++k) {
    runs.push_back(final_positions(method, coarsest_dt / std::pow(2.0, k), damping_ratio));
  }
  std::vector<double> log_h, log_d;
  for (int k = 0; k < levels; ++k) {
    log_h.push_back(std::log2(coarsest_dt) - k);
    log_d.push_back(std::log2((runs[k] - runs[k + 1]).abs().maxCoeff()));
  }
  const double n = static_cast<double>(levels);
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (int k = 0; k < levels; ++k) {
    sx += log_h[k];
    sy += log_d[k];
    sxx += log_h[k] * log_h[k];
    sxy += log_h[k] * log_d[k];
  }
  const double order = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  std::printf("%s: observed order %.3f over dt %.3g .. %.3g\n", std::string(method_name(method)).c_str(), order,
              coarsest_dt, coarsest_dt / std::pow(2.0, levels));
  return order;
}

TEST(Convergence, Rk4IsFourthOrder) {
  // Asymptotic from 1e-4 s down (omega_max h <= 0.4); above it the stiff modes lower the slope.
  const double p = observed_order(Method::rk4, 1e-4, 3);
  EXPECT_NEAR(p, 4.0, 0.2);
}

TEST(Convergence, VelocityVerletIsSecondOrder) {
  const double p = observed_order(Method::velocity_verlet, 2e-4, 3);
  EXPECT_NEAR(p, 2.0, 0.15);
}

// The new acceleration is evaluated at a predicted end velocity, so damping (a force that
// depends on velocity) keeps the second order.
TEST(Convergence, VelocityVerletIsSecondOrderWithDampedSprings) {
  const double p = observed_order(Method::velocity_verlet, 2e-4, 3, 0.1);
  EXPECT_NEAR(p, 2.0, 0.15);
}

TEST(Convergence, Rk4IsFourthOrderWithDampedSprings) {
  const double p = observed_order(Method::rk4, 1e-4, 3, 0.1);
  EXPECT_NEAR(p, 4.0, 0.2);
}

TEST(Convergence, SymplecticEulerIsFirstOrder) {
  const double p = observed_order(Method::symplectic_euler, 2e-4, 3);
  EXPECT_NEAR(p, 1.0, 0.15);
}

TEST(Convergence, ExplicitEulerIsFirstOrder) {
  // Explicit Euler grows the undamped cloth's stiff modes at any step; at these small steps the
  // growth over 0.2 s stays below the smooth motion's error.
  const double p = observed_order(Method::explicit_euler, 4e-6, 3);
  EXPECT_NEAR(p, 1.0, 0.15);
}

// The implicit methods, at steps up to 20 times RK4's stable step. Backward Euler damps every
// mode by exp(-omega^2 h t / 2): on the undamped cloth, the modes with omega^2 h T near 1 are
// damped by very different amounts at h and h / 2, which lowers its observed order until
// omega_max^2 h T << 1 (0.63 at 5e-4 s, 0.85 at 1.25e-4 s). With the springs damped at half of
// critical, as stiff fabric is, those modes are gone physically and the first order shows. BDF2
// and the midpoint rule show their second order undamped and damped.
TEST(Convergence, ImplicitMethodsHaveTheirOrder) {
  struct Case {
    Method method;
    double coarsest_dt;    // s
    double damping_ratio;  // of every spring type
    double order;          // expected
    double band;
  };
  const Case cases[] = {
      {Method::backward_euler, 5e-4, 0.5, 1.0, 0.15},
      {Method::bdf2, 5e-4, 0.0, 2.0, 0.2},
      {Method::bdf2, 5e-4, 0.1, 2.0, 0.2},
      {Method::implicit_midpoint, 2e-3, 0.0, 2.0, 0.2},
      {Method::implicit_midpoint, 2e-3, 0.1, 2.0, 0.2},
  };
  for (const Case& c : cases) {
    EXPECT_NEAR(observed_order(c.method, c.coarsest_dt, 3, c.damping_ratio), c.order, c.band)
        << method_name(c.method) << ", damping ratio " << c.damping_ratio;
  }
}

}  // namespace
}  // namespace drape
