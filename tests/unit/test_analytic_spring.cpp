// One spring between a pinned and a free particle, against the analytic solution.
//
// The free particle moves along the spring axis: m x'' = -k (x - L0) - c x', a damped
// harmonic oscillator with omega = sqrt(k / m) and damping ratio zeta = c / (2 sqrt(k m)).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "test_support.hpp"

namespace drape {
namespace {

constexpr double kRest = 0.1;                         // m
constexpr double kStiffness = 100.0;                  // N/m
constexpr double kMass = 0.01;                        // kg
constexpr double kAmplitude = 0.01;                   // m, initial stretch
const double kOmega = std::sqrt(kStiffness / kMass);  // 100 rad/s

struct Oscillator {
  Simulation sim;
  ClothId id;
  explicit Oscillator(Method method, double damping, double dt, double tolerance = 1e-6) {
    id = sim.add_cloth(test::two_particles(kRest, kStiffness, damping, kMass));
    sim.set_sleep(SleepSettings{false});
    sim.pin_at_rest(id, 0);
    Field3 x = sim.positions(id);
    x(1, 0) = kRest + kAmplitude;
    sim.set_state(id, x, Field3::Zero(2, 3));
    Stepping stepping;
    stepping.method = method;
    stepping.dt = dt;
    stepping.auto_dt = !is_implicit(method);  // the implicit methods' auto step is error-controlled:
                                              // steps of exactly dt, unless a test turns it on
    stepping.tolerance = tolerance;
    // The implicit methods' iteration at its tightest (one update a step: the spring is linear).
    stepping.newton_tolerance = 1e-12;
    sim.set_stepping(stepping);
  }
  double offset() const { return sim.positions(id)(1, 0) - kRest; }  // x - L0, m
  double speed() const { return sim.velocities(id)(1, 0); }          // x', m/s
  double amplitude() const { return std::hypot(offset(), speed() / kOmega); }
};

// x(t) - L0 for a start at rest from x - L0 = A.
double exact_offset(double t, double zeta) {
  const double wd = kOmega * std::sqrt(1.0 - zeta * zeta);
  return kAmplitude * std::exp(-zeta * kOmega * t) *
         (std::cos(wd * t) + zeta / std::sqrt(1.0 - zeta * zeta) * std::sin(wd * t));
}

constexpr double kDuration = 0.5;  // s: omega T = 50 rad, about 8 periods
constexpr double kStep = 5e-4;     // s: omega h = 0.05

// Largest |x - x_exact| over the run, sampled every frame of 10 steps.
double max_error(Oscillator& o, double zeta) {
  double worst = 0.0;
  const int frames = static_cast<int>(std::lround(kDuration / (10 * kStep)));
  for (int f = 1; f <= frames; ++f) {
    o.sim.advance(10 * kStep);
    worst = std::max(worst, std::abs(o.offset() - exact_offset(o.sim.time(), zeta)));
  }
  return worst;
}

TEST(AnalyticSpring, Rk4PhaseErrorIsFourthOrderSmall) {
  // RK4's phase error per step is (omega h)^5 / 120, so after omega T radians it is
  // (omega h)^4 / 120 * omega T = 2.6e-6 rad: the position error stays below 1e-5 A.
  Oscillator o(Method::rk4, 0.0, kStep);
  EXPECT_LT(max_error(o, 0.0), 1e-5 * kAmplitude);
}

TEST(AnalyticSpring, Rk4FollowsTheDampedSolution) {
  const double zeta = 0.05;
  Oscillator o(Method::rk4, zeta * 2.0 * std::sqrt(kStiffness * kMass), kStep);
  EXPECT_LT(max_error(o, zeta), 1e-5 * kAmplitude);
}

TEST(AnalyticSpring, VelocityVerletPhaseErrorIsSecondOrderSmall) {
  // Verlet's phase error per step is (omega h)^3 / 24: (omega h)^2 / 24 * omega T = 5.2e-3 rad.
  Oscillator o(Method::velocity_verlet, 0.0, kStep);
  const double error = max_error(o, 0.0);
  EXPECT_LT(error, 1e-2 * kAmplitude);
  EXPECT_GT(error, 1e-4 * kAmplitude);  // and it is a second-order method, not better
}

TEST(AnalyticSpring, SymplecticEulerStaysOnABoundedOrbit) {
  Oscillator o(Method::symplectic_euler, 0.0, kStep);
  EXPECT_LT(max_error(o, 0.0), 0.06 * kAmplitude);
  // It conserves the modified energy x^2 + v^2 / w^2 - h x v exactly: no secular drift.
  const double modified =
      o.offset() * o.offset() + o.speed() * o.speed() / (kOmega * kOmega) - kStep * o.offset() * o.speed();
  EXPECT_NEAR(modified, kAmplitude * kAmplitude, 1e-9 * kAmplitude * kAmplitude);
}

TEST(AnalyticSpring, ExplicitEulerGrowsExactlyAsTheory) {
  // Each explicit Euler step multiplies the amplitude sqrt(x^2 + (v/w)^2) by sqrt(1 + (w h)^2).
  Oscillator o(Method::explicit_euler, 0.0, kStep);
  const int steps = 1000;
  o.sim.advance(steps * kStep);
  ASSERT_EQ(o.sim.counters().steps, static_cast<std::uint64_t>(steps));
  const double amplitude = std::hypot(o.offset(), o.speed() / kOmega);
  const double expected = kAmplitude * std::pow(1.0 + kOmega * kOmega * kStep * kStep, steps / 2.0);
  EXPECT_NEAR(amplitude / expected, 1.0, 1e-9);
  EXPECT_GT(amplitude, 3.0 * kAmplitude);  // e^(omega h * omega T / 2) = e^1.25
}

TEST(AnalyticSpring, Dopri5MeetsItsTolerance) {
  Oscillator o(Method::dopri5, 0.0, kStep, 1e-10);
  const double tight_error = max_error(o, 0.0);
  EXPECT_LT(tight_error, 1e-7 * kAmplitude);
  Oscillator loose(Method::dopri5, 0.0, kStep, 1e-5);
  const double loose_error = max_error(loose, 0.0);
  EXPECT_LT(loose_error, 1e-2 * kAmplitude);
  // A looser tolerance takes fewer steps for a larger error.
  EXPECT_LT(loose.sim.counters().steps, o.sim.counters().steps);
  EXPECT_GT(loose_error, tight_error);
}

TEST(AnalyticSpring, BackwardEulerDampsExactlyAsTheory) {
  // Each step multiplies the amplitude sqrt(x^2 + (v / w)^2) by 1 / sqrt(1 + (w h)^2).
  Oscillator o(Method::backward_euler, 0.0, kStep);
  const int steps = 1000;
  o.sim.advance(steps * kStep);
  ASSERT_EQ(o.sim.counters().steps, static_cast<std::uint64_t>(steps));
  const double expected = kAmplitude * std::pow(1.0 + kOmega * kOmega * kStep * kStep, -steps / 2.0);
  EXPECT_NEAR(o.amplitude() / expected, 1.0, 1e-8);
  EXPECT_EQ(o.sim.counters().newton_iterations, o.sim.counters().steps);  // linear: one each
}

// The linearised step (one Newton iteration taken as it is) is backward Euler's own where the
// forces are linear, by either linear solver: the same damping per step.
TEST(AnalyticSpring, TheLinearisedStepIsBackwardEulersOnALinearSpring) {
  for (const LinearSolver solver : all_linear_solvers()) {
    Oscillator o(Method::backward_euler, 0.0, kStep);
    Stepping stepping = o.sim.stepping();
    stepping.newton_iterations = 1;
    stepping.newton_must_converge = false;
    stepping.linear_solver = solver;
    stepping.cg_tolerance = 1e-12;
    o.sim.set_stepping(stepping);
    const int steps = 1000;
    o.sim.advance(steps * kStep);
    const double expected = kAmplitude * std::pow(1.0 + kOmega * kOmega * kStep * kStep, -steps / 2.0);
    EXPECT_NEAR(o.amplitude() / expected, 1.0, 1e-8) << linear_solver_name(solver);
    EXPECT_EQ(o.sim.counters().linear_solves, static_cast<std::uint64_t>(steps)) << linear_solver_name(solver);
  }
}

TEST(AnalyticSpring, MidpointKeepsTheAmplitudeAndErrsInPhaseAtSecondOrder) {
  // |R| = 1 exactly; the phase error per step is (w h)^3 / 12: after w T = 50 rad,
  // (w h)^2 / 12 * 50 = 0.0104 rad, an error of about 0.0104 A.
  Oscillator o(Method::implicit_midpoint, 0.0, kStep);
  const double error = max_error(o, 0.0);
  EXPECT_NEAR(o.amplitude() / kAmplitude, 1.0, 1e-9);
  EXPECT_LT(error, 0.012 * kAmplitude);
  EXPECT_GT(error, 0.008 * kAmplitude);
}

TEST(AnalyticSpring, Bdf2FollowsTheSolutionAtSecondOrder) {
  // BDF2's error constant is 2/9: after w T = 50 rad its phase lags by about
  // 2/9 (w h)^2 w T = 0.028 rad, an error of about 0.028 A; it damps by O((w h)^4) per step.
  Oscillator o(Method::bdf2, 0.0, kStep);
  const double error = max_error(o, 0.0);
  EXPECT_LT(error, 0.04 * kAmplitude);
  EXPECT_GT(error, 0.01 * kAmplitude);
  EXPECT_GT(o.amplitude() / kAmplitude, 0.99);
}

TEST(AnalyticSpring, SecondOrderMethodsFollowTheDampedSolution) {
  const double zeta = 0.05;
  for (Method method : {Method::bdf2, Method::implicit_midpoint}) {
    Oscillator o(method, zeta * 2.0 * std::sqrt(kStiffness * kMass), kStep);
    EXPECT_LT(max_error(o, zeta), 0.04 * kAmplitude) << method_name(method);
  }
}

// The implicit methods' error control (auto_dt) keeps each step's local error at the tolerance,
// so that a method of order p errs globally like tol^(p / (p + 1)) in tol^(-1 / (p + 1)) steps:
// a hundredfold tighter tolerance gives backward Euler 10 times, BDF2 and the midpoint rule 21.5
// times less error, in 10 and 4.6 times as many steps.
TEST(AnalyticSpring, TheImplicitErrorControlErrsInProportionToItsTolerance) {
  const double loose = 1e-6, tight = 1e-8;
  for (Method method : {Method::backward_euler, Method::bdf2, Method::implicit_midpoint}) {
    const auto run = [&](double tolerance, std::uint64_t& steps) {
      Oscillator o(method, 0.0, 1.0, tolerance);  // steps of at most a frame (10 kStep)
      Stepping stepping = o.sim.stepping();
      stepping.auto_dt = true;
      o.sim.set_stepping(stepping);
      const double error = max_error(o, 0.0);
      steps = o.sim.counters().steps;
      return error;
    };
    std::uint64_t loose_steps = 0, tight_steps = 0;
    const double loose_error = run(loose, loose_steps), tight_error = run(tight, tight_steps);
    const double p = method_order(method), exponent = p / (p + 1.0);
    const double error_exponent = std::log(loose_error / tight_error) / std::log(loose / tight);
    const double steps_exponent =
        std::log(static_cast<double>(tight_steps) / static_cast<double>(loose_steps)) / std::log(loose / tight);
    std::printf("%s: error %.3g -> %.3g (exponent %.3f), steps %llu -> %llu (exponent %.3f)\n",
                std::string(method_name(method)).c_str(), loose_error, tight_error, error_exponent,
                static_cast<unsigned long long>(loose_steps), static_cast<unsigned long long>(tight_steps),
                steps_exponent);
    EXPECT_NEAR(error_exponent, exponent, 0.1) << method_name(method);
    EXPECT_NEAR(steps_exponent, 1.0 / (p + 1.0), 0.05) << method_name(method);
  }
}

TEST(AnalyticSpring, PinnedParticleNeverMoves) {
  Oscillator o(Method::rk4, 0.0, kStep);
  const Vec3 start = o.sim.positions(o.id).row(0).transpose();
  test::run_frames(o.sim, 100, 10 * kStep);
  EXPECT_EQ(Vec3(o.sim.positions(o.id).row(0).transpose()), start);
  EXPECT_EQ(Vec3(o.sim.velocities(o.id).row(0).transpose()), Vec3::Zero());
}

}  // namespace
}  // namespace drape
