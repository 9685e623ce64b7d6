// The implicit methods (backward Euler, BDF2, implicit midpoint): their matrix against finite
// differences, unconditional stability, Newton's convergence and its reported failures, pins,
// threads and bad settings. (One spring against the analytic solution: test_analytic_spring.cpp;
// observed orders: test_convergence.cpp; obstacles: test_collisions.cpp.)

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "discrete_gradient.hpp"
#include "drape/core/accelerations.hpp"
#include "drape/core/scenes.hpp"
#include "jacobian.hpp"
#include "lattice_system.hpp"
#include "test_support.hpp"
#include "thread_pool.hpp"

namespace drape {
namespace {

const Method kImplicit[] = {Method::backward_euler, Method::bdf2, Method::implicit_midpoint};

// --- the matrix ---

// A = M - beta dF/dv - beta^2 dF/dx against central differences of the force kernel, on a
// stretched fabric (every spring in tension, so nothing is projected out) at rest, with
// aerodynamic wind and global damping: every force term's Jacobian but those the matrix leaves
// out by design, which vanish at rest in still air (jacobian.hpp).
TEST(Implicit, MatrixIsTheForcesJacobian) {
  for (const bool cut : {false, true}) {
    ClothSpec spec = test::flat_sheet(6, 5, 0.5, 0.4);
    spec.fabric = *fabric_preset("cotton");
    spec.forces.gravity = Vec3(0.0, -9.81, 0.0);
    spec.forces.damping = 0.02;
    spec.forces.wind = {WindModel::aerodynamic, Vec3::Zero(), 0.7};
    if (cut) {
      ClothShape disc;
      disc.radius = 0.19;
      spec.shape = disc;
    }
    const ClothModel model = make_cloth_model(spec);
    Field3 x = initial_positions(spec) * 1.01;                                             // 1 % stretch
    for (int p = 0; p < model.particle_count(); ++p) x(p, 2) = 0.003 * std::sin(1.7 * p);  // not flat
    const Field3 v = Field3::Zero(x.rows(), 3);
    const int n = model.particle_count();
    const double beta = 0.01;
    detail::LatticeSystem system;
    system.shape(model.nx, model.ny, {});  // every particle an unknown, absent ones too
    system.begin(std::vector<char>(n, 0), model.mass);
    detail::assemble_step_matrix(model, x, beta, nullptr, false, system);
    const Eigen::SparseMatrix<double> full = system.lower().selfadjointView<Eigen::Lower>();
    const Eigen::MatrixXd a(full);

    // Column 3 q + c of dF/dx and dF/dv, F_p = m_p a_p.
    Eigen::MatrixXd expected = Eigen::MatrixXd::Zero(3 * n, 3 * n);
    Field3 plus, minus;
    const double eps = 1e-7;
    for (int q = 0; q < n; ++q) {
      for (int c = 0; c < 3; ++c) {
        for (const bool velocity : {false, true}) {
          Field3 xs = x, vs = v;
          Field3& moved = velocity ? vs : xs;
          moved(q, c) += eps;
          accelerations(model, xs, vs, plus);
          moved(q, c) -= 2 * eps;
          accelerations(model, xs, vs, minus);
          const double factor = velocity ? beta : beta * beta;
          for (int p = 0; p < n; ++p) {
            for (int r = 0; r < 3; ++r) {
              expected(3 * p + r, 3 * q + c) -=
                  factor * model.particle_mass(p) * (plus(p, r) - minus(p, r)) / (2 * eps);
            }
          }
        }
      }
    }
    for (int p = 0; p < n; ++p) expected.block<3, 3>(3 * p, 3 * p) += model.particle_mass(p) * Mat3::Identity();
    // An absent particle has no mass and no forces: the matrix is the forces' Jacobian on the
    // present ones and holds only its diagonal (its m_p = 0, plus nothing) elsewhere.
    for (int p = 0; p < n; ++p) {
      if (model.present(p)) continue;
      expected.block(3 * p, 0, 3, 3 * n).setZero();
      expected.block(0, 3 * p, 3 * n, 3).setZero();
    }
    const double scale = a.cwiseAbs().maxCoeff();
    EXPECT_LT((a - expected).cwiseAbs().maxCoeff(), 1e-6 * scale) << (cut ? "disc" : "whole");
  }
}

// A particle held on a contact plane (LatticeSystem::hold): the solution y of the filtered
// system has no part along the plane's normal n, and A y - b (A unfiltered) vanishes at every
// other particle and is along n at the held one: y is the solution of A y = b + lambda n
// restricted to the plane, the obstacle's reaction lambda n taking up the rest.
TEST(Implicit, AHeldParticleMovesOnlyInItsContactPlane) {
  ClothSpec spec = test::flat_sheet(6, 5, 0.5, 0.4);
  spec.fabric = *fabric_preset("cotton");
  const ClothModel model = make_cloth_model(spec);
  Field3 x = initial_positions(spec) * 1.01;
  for (int p = 0; p < model.particle_count(); ++p) x(p, 2) = 0.003 * std::sin(1.7 * p);
  const int n = model.particle_count();
  const double beta = 0.01;
  detail::LatticeSystem system;
  system.shape(model.nx, model.ny, {});
  system.begin(std::vector<char>(n, 0), model.mass);
  detail::assemble_step_matrix(model, x, beta, nullptr, false, system);
  const Eigen::MatrixXd a(Eigen::SparseMatrix<double>(system.lower().selfadjointView<Eigen::Lower>()));
  const int held = 13;
  const Vec3 normal = Vec3(0.3, 1.0, -0.2).normalized();
  system.begin(std::vector<char>(n, 0), model.mass);
  system.hold(held, normal);
  detail::assemble_step_matrix(model, x, beta, nullptr, false, system);
  ASSERT_TRUE(system.factor());
  Eigen::VectorXd b(3 * n);
  for (int k = 0; k < 3 * n; ++k) b[k] = std::cos(0.37 * k);
  b.segment<3>(3 * held) -= normal.dot(b.segment<3>(3 * held)) * normal;  // no part along n
  Eigen::VectorXd y = b;
  system.solve(y);
  EXPECT_LT(std::abs(normal.dot(y.segment<3>(3 * held))), 1e-12 * y.norm());
  Eigen::VectorXd defect = a * y - b;
  const double reaction = normal.dot(defect.segment<3>(3 * held));
  EXPECT_GT(std::abs(reaction), 1e-3 * b.norm());  // the plane does take something up
  defect.segment<3>(3 * held) -= reaction * normal;
  EXPECT_LT(defect.cwiseAbs().maxCoeff(), 1e-10 * b.norm());
}

// The midpoint rule's matrix: M - beta^2 d/dx_m of its springs' discrete-gradient forces
// (discrete_gradient.hpp) with the step's start held, against central differences, where the
// midpoint has moved off the start and the discrete gradient differs from the midpoint force:
// a cloth stretched by 3 % from a start stretched by 1 %. (Where a spring also turns over the
// step, the exact Jacobian is not symmetric and the matrix is its approximation, jacobian.cpp.)
TEST(Implicit, MidpointMatrixIsTheDiscreteGradientsJacobian) {
  const ClothSpec spec = scenes::swinging_cloth(5, 1e3, 1e-3, 0.0);
  const ClothModel model = make_cloth_model(spec);
  const int n = model.particle_count();
  const Field3 start = initial_positions(spec) * 1.01;
  Field3 mid = initial_positions(spec) * 1.03;
  mid.col(1) += 0.2;  // and moved out of the plane
  const Field3 v = Field3::Zero(n, 3);
  const double beta = 0.01;
  detail::LatticeSystem system;
  system.shape(model.nx, model.ny, {});
  system.begin(std::vector<char>(n, 0), model.mass);
  detail::assemble_step_matrix(model, mid, beta, &start, false, system);
  const Eigen::MatrixXd a(Eigen::SparseMatrix<double>(system.lower().selfadjointView<Eigen::Lower>()));
  const auto forces = [&](const Field3& xm, Field3& out) {
    accelerations(model, xm, v, out);
    detail::add_discrete_gradient(model, start, xm, out);
  };
  Eigen::MatrixXd expected = Eigen::MatrixXd::Zero(3 * n, 3 * n);
  Field3 plus, minus;
  const double eps = 1e-7;
  for (int q = 0; q < n; ++q) {
    for (int c = 0; c < 3; ++c) {
      Field3 xs = mid;
      xs(q, c) += eps;
      forces(xs, plus);
      xs(q, c) -= 2 * eps;
      forces(xs, minus);
      for (int p = 0; p < n; ++p) {
        for (int r = 0; r < 3; ++r) {
          expected(3 * p + r, 3 * q + c) -=
              beta * beta * model.particle_mass(p) * (plus(p, r) - minus(p, r)) / (2 * eps);
        }
      }
    }
  }
  for (int p = 0; p < n; ++p) expected.block<3, 3>(3 * p, 3 * p) += model.particle_mass(p) * Mat3::Identity();
  EXPECT_LT((a - expected).cwiseAbs().maxCoeff(), 1e-6 * a.cwiseAbs().maxCoeff());
}

// --- cloths ---

// The stiff reference cloth of drape bench precision: 1 m at 0.13 kg/m^2, pinned at two corners,
// every spring type of stiffness k, damped at 1 % of critical.
ClothSpec stiff_cloth(int n, double stiffness) {
  const double mass = 0.13 / (static_cast<double>(n) * n);
  return scenes::swinging_cloth(n, stiffness, mass, 0.01);
}

// Adds stiff_cloth(n, stiffness) to sim, never put to sleep.
ClothId add_awake_stiff_cloth(Simulation& sim, int n, double stiffness) {
  const ClothId id = sim.add_cloth(stiff_cloth(n, stiffness));
  sim.set_sleep(SleepSettings{false});
  return id;
}

// Backward Euler and BDF2 at one step per frame on k = 1e6 N/m, where omega_max h is about 1e3
// (RK4 would need 400 steps): finite, bounded and never gaining energy for 1000 frames. (The
// implicit midpoint rule is stable at every step on linear springs only: on this cloth the
// springs' turning feeds its undamped stiff modes until the speed check stops it, a known trait
// of the rule on stiff nonlinear problems; drape bench stability reports it.)
TEST(Implicit, StableAtOneStepPerFrameOnAVeryStiffCloth) {
  for (Method method : {Method::backward_euler, Method::bdf2}) {
    Simulation sim;
    const ClothId id = add_awake_stiff_cloth(sim, 10, 1e6);
    Stepping stepping;
    stepping.method = method;
    stepping.substeps = 1;
    sim.set_stepping(stepping);
    const double start = sim.energy(id).total();
    const double scale = 0.13 * 9.81 * 1.0;  // J: the cloth's weight over its size
    double most_energy = start, most_strain = 0.0;
    for (int frame = 0; frame < 1000; ++frame) {
      sim.advance(1.0 / 60.0);
      ASSERT_FALSE(sim.health(id).diverged) << method_name(method) << ": " << sim.health(id).reason;
      most_energy = std::max(most_energy, sim.energy(id).total());
      most_strain = std::max(most_strain, sim.max_strain(id));
    }
    EXPECT_LT(most_energy - start, 1e-3 * scale) << method_name(method);
    EXPECT_LT(most_strain, 0.01) << method_name(method);
    EXPECT_EQ(sim.counters().steps, 1000u + sim.counters().newton_failures) << method_name(method);
  }
}

// Undamped, the midpoint rule with its discrete-gradient springs keeps the energy over 10 s at one
// step per frame (to Newton's tolerance), where backward Euler loses most of the swing's and BDF2
// part of it; the plain midpoint force (the kernel's at the midpoint) is not conservative.
TEST(Implicit, TheMidpointRuleKeepsTheEnergyOfAnUndampedCloth) {
  double change[3];
  for (int k = 0; k < 3; ++k) {
    Simulation sim;
    ClothSpec spec = stiff_cloth(10, 2e3);
    for (SpringCoefficients* f : {&spec.material.structural, &spec.material.shear, &spec.material.flex})
      f->damping = 0.0;
    const ClothId id = sim.add_cloth(spec);
    sim.set_sleep(SleepSettings{false});
    Stepping stepping;
    stepping.method = kImplicit[k];
    stepping.substeps = 1;
    sim.set_stepping(stepping);
    const double start = sim.energy(id).total();
    test::run_frames(sim, 600, 1.0 / 60.0);
    ASSERT_FALSE(sim.health(id).diverged) << sim.health(id).reason;
    change[k] = (sim.energy(id).total() - start) / (0.13 * 9.81 * 1.0);  // of the weight over the size
  }
  std::printf("energy change over 10 s, of m g L: backward_euler %.3g, bdf2 %.3g, implicit_midpoint %.3g\n", change[0],
              change[1], change[2]);
  EXPECT_LT(std::abs(change[2]), 1e-3);  // midpoint
  EXPECT_LT(change[0], -0.1);            // backward Euler
  EXPECT_LT(change[0], change[1]);       // BDF2 loses less
  EXPECT_LT(change[1], 0.0);
}

// Newton's iteration reaches the tolerance on the stiff reference scene at one step per frame in
// a bounded number of iterations: at most 12 a step on average, and a step on halves (a failed
// attempt) at most once in 20.
TEST(Implicit, NewtonConvergesInFewIterationsOnTheStiffScenes) {
  for (double stiffness : {2e3}) {
    for (Method method : {Method::backward_euler, Method::bdf2}) {
      Simulation sim;
      const ClothId id = sim.add_cloth(stiff_cloth(16, stiffness));
      Stepping stepping;
      stepping.method = method;
      stepping.substeps = 1;
      sim.set_stepping(stepping);
      test::run_frames(sim, 60, 1.0 / 60.0);
      ASSERT_FALSE(sim.health(id).diverged) << sim.health(id).reason;
      const WorkCounters& c = sim.counters();
      EXPECT_LE(20 * c.newton_failures, c.steps) << method_name(method) << " k " << stiffness;
      EXPECT_LE(c.newton_iterations, 12 * c.steps) << method_name(method) << " k " << stiffness;
      EXPECT_LE(c.factorizations, c.newton_iterations);
      EXPECT_EQ(c.linear_solves, c.newton_iterations);
    }
  }
}

// An iteration limit of 1 with a tolerance no step meets: every attempt is reported, the step is
// retried on halves down to 1/16, and the cloth is declared diverged with the reason; its state
// is the one before the step, never a step that did not converge.
TEST(Implicit, ANewtonIterationThatDoesNotConvergeIsReportedAndRetriedNeverAccepted) {
  for (Method method : kImplicit) {
    Simulation sim;
    const ClothId id = sim.add_cloth(stiff_cloth(8, 1e5));
    Stepping stepping;
    stepping.method = method;
    stepping.substeps = 1;
    sim.set_stepping(stepping);
    sim.advance(1.0 / 60.0);
    const Field3 x = sim.positions(id), v = sim.velocities(id);
    stepping.newton_iterations = 1;
    stepping.newton_tolerance = 1e-12;
    sim.set_stepping(stepping);
    sim.reset_counters();
    const FrameReport report = sim.advance(1.0 / 60.0);
    EXPECT_EQ(report.diverged, std::vector<ClothId>{id}) << method_name(method);
    EXPECT_EQ(sim.health(id).reason, "Newton's iteration did not converge in 1 iterations, even on 1/16 of the step");
    // The whole step, then the first half, its first half ... down to 1/16: five attempts.
    EXPECT_EQ(sim.counters().newton_failures, 5u);
    EXPECT_EQ(sim.counters().steps, 0u);
    EXPECT_TRUE((sim.positions(id) == x).all() && (sim.velocities(id) == v).all());
  }
}

// A step too long for the iteration limit converges as halves: counted, not a divergence.
TEST(Implicit, AStepThatConvergesOnlyInHalvesIsRetriedAndGoesOn) {
  Simulation sim;
  const ClothId id = sim.add_cloth(stiff_cloth(12, 1e5));
  Stepping stepping;
  stepping.method = Method::backward_euler;
  stepping.substeps = 1;
  stepping.newton_iterations = 3;
  sim.set_stepping(stepping);
  test::run_frames(sim, 30, 1.0 / 60.0);
  EXPECT_FALSE(sim.health(id).diverged) << sim.health(id).reason;
  EXPECT_GT(sim.counters().newton_failures, 0u);
  EXPECT_GT(sim.counters().steps, 30u);  // the halves are steps of their own
}

// Pinned particles follow their prescribed motion exactly, a grab pulls its particle to the
// target, and the cloth's other particles follow, with every implicit method.
TEST(Implicit, PinsAndGrabsMoveAsPrescribed) {
  for (Method method : kImplicit) {
    Simulation sim;
    const ClothId id = sim.add_cloth(scenes::hanging_cloth(12));
    Stepping stepping;
    stepping.method = method;
    stepping.substeps = 2;
    sim.set_stepping(stepping);
    const int corner = sim.pins(id).front().particle;
    const Vec3 start = sim.positions(id).row(corner).transpose();
    const Vec3 velocity(0.3, 0.0, -0.2);
    sim.pin(id, corner, start, velocity);
    const int grabbed = 5 * 12 + 6;
    const Vec3 target = sim.positions(id).row(grabbed).transpose().matrix() + Vec3(0.0, 0.0, 0.3);
    sim.grab(id, grabbed, target);
    test::run_frames(sim, 60, 1.0 / 60.0);
    ASSERT_FALSE(sim.health(id).diverged) << sim.health(id).reason;
    const Vec3 expected = start + sim.time() * velocity;
    EXPECT_LT((sim.positions(id).row(corner).transpose().matrix() - expected).norm(), 1e-12) << method_name(method);
    EXPECT_LT((sim.positions(id).row(grabbed).transpose().matrix() - target).norm(), 0.02) << method_name(method);
  }
}

// The same bits on one thread and on two (two bands of rows).
TEST(Implicit, SameBitsOnAnyThreadCount) {
  // Every method with the factorisation; backward Euler also with conjugate gradients, converged
  // and as the linearised step.
  struct Case {
    Method method;
    LinearSolver solver;
    bool must_converge;
  };
  const Case cases[] = {{Method::backward_euler, LinearSolver::cholesky, true},
                        {Method::bdf2, LinearSolver::cholesky, true},
                        {Method::implicit_midpoint, LinearSolver::cholesky, true},
                        {Method::backward_euler, LinearSolver::cg, true},
                        {Method::backward_euler, LinearSolver::cg, false}};
  for (const Case& c : cases) {
    std::uint64_t hashes[2];
    ThreadPool pool(2);
    for (int run = 0; run < 2; ++run) {
      Simulation sim;
      ClothSpec spec = stiff_cloth(12, 2e4);
      spec.forces.wind = {WindModel::aerodynamic, Vec3(0.0, 0.0, 3.0), 0.5};
      sim.add_cloth(spec);
      Stepping stepping;
      stepping.method = c.method;
      stepping.substeps = 2;
      stepping.linear_solver = c.solver;
      stepping.newton_must_converge = c.must_converge;
      if (!c.must_converge) stepping.newton_iterations = 1;
      sim.set_stepping(stepping);
      if (run == 1) sim.set_executor(&pool, 1);
      test::run_frames(sim, 20, 1.0 / 60.0);
      hashes[run] = test::state_hash(sim);
    }
    EXPECT_EQ(hashes[0], hashes[1]) << method_name(c.method) << " " << linear_solver_name(c.solver) << " "
                                    << c.must_converge;
  }
}

// Out of range Newton settings are refused with a reason that names them.
TEST(Implicit, BadNewtonSettingsAreRefused) {
  Stepping s;
  s.newton_tolerance = 0.0;
  EXPECT_EQ(validate(s), "newton_tolerance must be a number in [1e-12, 0.1] m, got 0");
  s.newton_tolerance = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(validate(s).find("newton_tolerance"), std::string::npos);
  s = Stepping{};
  s.newton_iterations = 0;
  EXPECT_EQ(validate(s), "newton_iterations must be a whole number in [1, 1000], got 0");
  s.newton_iterations = 1001;
  EXPECT_NE(validate(s).find("newton_iterations"), std::string::npos);
  s = Stepping{};
  s.cg_tolerance = 0.0;
  EXPECT_EQ(validate(s), "cg_tolerance must be a number in [1e-12, 0.5], got 0");
  s.cg_tolerance = 0.6;
  EXPECT_EQ(validate(s), "cg_tolerance must be a number in [1e-12, 0.5], got 0.6");
  s = Stepping{};
  s.method = Method::bdf2;
  EXPECT_EQ(validate(s), "");
}

// Conjugate gradients on a step's (projected) matrix: the residual they stop at is below their
// tolerance, and their solution is the factorisation's to within what that residual allows.
TEST(Implicit, ConjugateGradientsSolveTheStepsSystemToTheirTolerance) {
  const ClothSpec spec = stiff_cloth(12, 2e3);
  const ClothModel model = make_cloth_model(spec);
  const int n = model.particle_count();
  Field3 x = initial_positions(spec) * 1.01;                         // 1 % stretch
  for (int p = 0; p < n; ++p) x(p, 1) += 0.003 * std::sin(1.7 * p);  // rippled
  std::vector<char> fixed(n, 0);
  for (const int p : pin_preset_particles(spec.pins, model)) fixed[p] = 1;
  detail::LatticeSystem system;
  system.shape(model.nx, model.ny, {});
  system.begin(fixed, model.mass);
  const Vec3 normal = Vec3(0.3, 1.0, -0.2).normalized();
  system.hold(n / 2, normal);  // one particle held on a tilted plane, as on an obstacle
  detail::assemble_step_matrix(model, x, 1.0 / 60.0, nullptr, true, system);
  const Eigen::SparseMatrix<double> a = system.lower().selfadjointView<Eigen::Lower>();
  Eigen::VectorXd b(3 * n);
  for (int k = 0; k < 3 * n; ++k) b[k] = fixed[k / 3] ? 0.0 : std::cos(0.37 * k);
  b.segment<3>(3 * (n / 2)) -= normal.dot(b.segment<3>(3 * (n / 2))) * normal;  // none along its normal
  ASSERT_TRUE(system.factor());
  Eigen::VectorXd exact = b;
  system.solve(exact);
  EXPECT_LT(std::abs(normal.dot(exact.segment<3>(3 * (n / 2)))), 1e-12 * exact.norm());  // the filter's
  for (const double tolerance : {1e-2, 1e-8}) {
    system.precondition();
    Eigen::VectorXd y = b;
    const int iterations = system.solve_iteratively(y, tolerance);
    EXPECT_GT(iterations, 0);
    EXPECT_LE((a * y - b).norm(), tolerance * b.norm()) << tolerance;
    // |y - y*| <= |A^-1| |A y - b|, and the projected A is at least the masses (its stiffness
    // and damping parts are positive semidefinite; fixed rows and the held normal have m):
    // |A^-1| <= 1 / m_min.
    double lightest = model.mass;
    for (int p = 0; p < n; ++p) lightest = std::min(lightest, model.particle_mass(p));
    EXPECT_LE((y - exact).norm(), tolerance * b.norm() / lightest) << tolerance;
  }
}

// Newton's iteration with conjugate gradients reaches the solution the factorisation does: the
// same steps to within the iteration's tolerance.
TEST(Implicit, NewtonWithConjugateGradientsTakesTheFactorisationsSteps) {
  for (Method method : kImplicit) {
    Field3 x[2];
    for (const LinearSolver solver : all_linear_solvers()) {
      Simulation sim;
      const ClothId id = add_awake_stiff_cloth(sim, 10, 2e3);
      Stepping stepping;
      stepping.method = method;
      stepping.substeps = 4;
      stepping.newton_tolerance = 1e-10;
      stepping.linear_solver = solver;
      stepping.cg_tolerance = 1e-6;
      sim.set_stepping(stepping);
      test::run_frames(sim, 10, 1.0 / 60.0);
      ASSERT_FALSE(sim.health(id).diverged) << sim.health(id).reason;
      EXPECT_EQ(sim.counters().newton_failures, 0u) << method_name(method);
      const bool cg = solver == LinearSolver::cg;
      EXPECT_EQ(sim.counters().factorizations == 0, cg) << method_name(method);
      EXPECT_EQ(sim.counters().cg_iterations > 0, cg) << method_name(method);
      x[cg] = sim.positions(id);
    }
    EXPECT_LT((x[0] - x[1]).abs().maxCoeff(), 1e-7) << method_name(method);
  }
}

// The linearised step (one Newton iteration taken as it is, conjugate gradients at 1e-2: the
// production solvers') on the stiff cloth at one step per frame: never retried, one linear solve
// per step, and bounded. Linearised about the step's start it stretches the cloth by 0.4 %; about
// the extrapolated velocity the full iteration starts from, by 190 % within 0.5 s.
TEST(Implicit, TheLinearisedStepSolvesOnceAStepAndStaysBounded) {
  Simulation sim;
  const ClothId id = add_awake_stiff_cloth(sim, 16, 2e3);
  Stepping stepping;
  stepping.method = Method::backward_euler;
  stepping.substeps = 1;
  use_linearised_step(stepping);
  sim.set_stepping(stepping);
  double most_strain = 0.0;
  for (int frame = 0; frame < 60; ++frame) {
    sim.advance(1.0 / 60.0);
    ASSERT_FALSE(sim.health(id).diverged) << sim.health(id).reason;
    most_strain = std::max(most_strain, sim.max_strain(id));
  }
  const WorkCounters& c = sim.counters();
  EXPECT_EQ(c.steps, 60u);
  EXPECT_EQ(c.newton_failures, 0u);
  EXPECT_EQ(c.newton_iterations, 60u);
  EXPECT_EQ(c.linear_solves, 60u);
  EXPECT_LT(most_strain, 0.01);
}

// The error control (auto_dt) on the 16 x 16 swinging cloth over 0.2 s, steps of at most a
// frame (0.01 s), against RK4 at 2.5e-5 s: a hundredfold tighter tolerance costs steps as the
// controller's law says, tol^(-1 / (p + 1)) (backward Euler 10 times as many, BDF2 and the
// midpoint rule 4.6 times), and cuts the error at least fourfold (measured: 5.5, 10 and 18
// times); every step it rejects is counted, and they stay few.
TEST(Implicit, TheErrorControlFollowsItsToleranceOnASwingingCloth) {
  const auto run = [](Method method, double dt, bool controlled, double tolerance, WorkCounters& counters) {
    Simulation sim;
    const ClothId id = test::add_swinging_cloth(sim, 16, method, dt);
    Stepping stepping = sim.stepping();
    stepping.auto_dt = controlled;
    stepping.tolerance = tolerance;
    stepping.newton_tolerance = 1e-10;  // far below the errors measured
    sim.set_stepping(stepping);
    test::run_frames(sim, 20, 0.01);
    EXPECT_FALSE(sim.health(id).diverged) << method_name(method) << ": " << sim.health(id).reason;
    counters = sim.counters();
    return Field3(sim.positions(id));
  };
  WorkCounters c;
  const Field3 reference = run(Method::rk4, 2.5e-5, false, 1e-6, c);
  const double loose = 1e-5, tight = 1e-7;
  for (Method method : kImplicit) {
    WorkCounters lc, tc;
    const double loose_error = (run(method, 0.01, true, loose, lc) - reference).abs().maxCoeff();
    const double tight_error = (run(method, 0.01, true, tight, tc) - reference).abs().maxCoeff();
    const double p = method_order(method);
    const double steps_exponent =
        std::log(static_cast<double>(tc.steps) / static_cast<double>(lc.steps)) / std::log(loose / tight);
    std::printf("%s: %llu -> %llu steps (exponent %.3f), error %.3g -> %.3g m, %llu and %llu rejected\n",
                std::string(method_name(method)).c_str(), static_cast<unsigned long long>(lc.steps),
                static_cast<unsigned long long>(tc.steps), steps_exponent, loose_error, tight_error,
                static_cast<unsigned long long>(lc.rejected_steps), static_cast<unsigned long long>(tc.rejected_steps));
    EXPECT_NEAR(steps_exponent, 1.0 / (p + 1.0), 0.1) << method_name(method);
    EXPECT_LT(4.0 * tight_error, loose_error) << method_name(method);
    for (const WorkCounters* k : {&lc, &tc}) {
      EXPECT_GT(k->rejected_steps, 0u) << method_name(method);
      EXPECT_LT(10 * k->rejected_steps, k->steps) << method_name(method);
    }
  }
}

// A fixed number of steps per frame (substeps) or auto_dt off takes no error control: exactly
// those steps, none rejected, whatever the tolerance.
TEST(Implicit, FixedStepsAreNeverErrorControlled) {
  for (const bool fixed_count : {true, false}) {
    Simulation sim;
    const ClothId id = test::add_swinging_cloth(sim, 12, Method::bdf2, 0.01);
    Stepping stepping = sim.stepping();
    stepping.tolerance = 1e-12;
    if (fixed_count) {
      stepping.auto_dt = true;
      stepping.substeps = 1;
    }
    sim.set_stepping(stepping);
    test::run_frames(sim, 10, 0.01);
    ASSERT_FALSE(sim.health(id).diverged);
    EXPECT_EQ(sim.counters().steps, 10u);
    EXPECT_EQ(sim.counters().rejected_steps, 0u);
  }
}

// In small steps the first guess (here the start's rest) already has a defect below the Newton
// tolerance, beta^2 |g| = 4e-10 m at h = 1/24000 s: still every step takes an update, and a
// free cloth falls as g t^2 / 2 (backward Euler by g t (t + h) / 2, 0.08 % farther here).
TEST(Implicit, AClothAtRestStartsToFallInTinySteps) {
  for (Method method : kImplicit) {
    Simulation sim;
    ClothSpec spec = scenes::swinging_cloth(8);
    spec.pins = PinPreset::none;
    const ClothId id = sim.add_cloth(spec);
    sim.set_sleep(SleepSettings{false});
    Stepping stepping;
    stepping.method = method;
    stepping.substeps = 400;
    sim.set_stepping(stepping);
    const double start = sim.positions(id).col(1).mean();
    test::run_frames(sim, 3, 1.0 / 60.0);
    const double t = sim.time(), fallen = start - sim.positions(id).col(1).mean();
    EXPECT_NEAR(fallen / (0.5 * spec.forces.gravity.norm() * t * t), 1.0, 0.005) << method_name(method);
    EXPECT_EQ(sim.counters().newton_iterations, 1200u) << method_name(method);  // one update a step
  }
}

}  // namespace
}  // namespace drape
