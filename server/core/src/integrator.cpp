#include "drape/core/integrator.hpp"

#include <cmath>
#include <sstream>

#include "names.hpp"

namespace drape {

namespace {
constexpr detail::Named<Method> kMethods[] = {
    {Method::explicit_euler, "explicit_euler"},
    {Method::symplectic_euler, "symplectic_euler"},
    {Method::velocity_verlet, "velocity_verlet"},
    {Method::rk4, "rk4"},
    {Method::dopri5, "dopri5"},
    {Method::backward_euler, "backward_euler"},
    {Method::bdf2, "bdf2"},
    {Method::implicit_midpoint, "implicit_midpoint"},
};
constexpr detail::Named<LinearSolver> kLinearSolvers[] = {
    {LinearSolver::cholesky, "cholesky"},
    {LinearSolver::cg, "cg"},
};
}  // namespace

std::string_view linear_solver_name(LinearSolver solver) { return detail::name_of(kLinearSolvers, solver); }

std::optional<LinearSolver> parse_linear_solver(std::string_view name) {
  return detail::value_of(kLinearSolvers, name);
}

const std::vector<LinearSolver>& all_linear_solvers() {
  static const std::vector<LinearSolver> solvers{LinearSolver::cholesky, LinearSolver::cg};
  return solvers;
}

std::string_view method_name(Method method) { return detail::name_of(kMethods, method); }

const std::vector<Method>& all_methods() {
  static const std::vector<Method> methods = [] {
    std::vector<Method> out;
    for (const auto& entry : kMethods) out.push_back(entry.value);
    return out;
  }();
  return methods;
}

std::optional<Method> parse_method(std::string_view name) { return detail::value_of(kMethods, name); }

int method_order(Method method) {
  switch (method) {
    case Method::explicit_euler:
    case Method::symplectic_euler:
    case Method::backward_euler:
      return 1;
    case Method::velocity_verlet:
    case Method::bdf2:
    case Method::implicit_midpoint:
      return 2;
    case Method::rk4:
      return 4;
    case Method::dopri5:
      return 5;
  }
  return 0;
}

bool is_implicit(Method method) {
  return method == Method::backward_euler || method == Method::bdf2 || method == Method::implicit_midpoint;
}

std::string validate(const Stepping& stepping) {
  std::ostringstream out;
  if (!std::isfinite(stepping.dt) || stepping.dt <= 0.0 || stepping.dt > 1.0) {
    out << "dt must be a finite number in (0, 1] s, got " << stepping.dt;
  } else if (!std::isfinite(stepping.safety) || stepping.safety <= 0.0 || stepping.safety > 1.0) {
    out << "safety must be a number in (0, 1], got " << stepping.safety;
  } else if (!std::isfinite(stepping.tolerance) || stepping.tolerance < 1e-14 || stepping.tolerance > 1.0) {
    out << "tolerance must be a number in [1e-14, 1], got " << stepping.tolerance;
  } else if (stepping.substeps < 0 || stepping.substeps > 10000000) {
    out << "substeps must be 0 (derive from dt) or a whole number up to 1e7, got " << stepping.substeps;
  } else if (stepping.max_substeps < 1 || stepping.max_substeps > 10000000) {
    out << "max_substeps must be in [1, 1e7], got " << stepping.max_substeps;
  } else if (!std::isfinite(stepping.newton_tolerance) || stepping.newton_tolerance < 1e-12 ||
             stepping.newton_tolerance > 0.1) {
    out << "newton_tolerance must be a number in [1e-12, 0.1] m, got " << stepping.newton_tolerance;
  } else if (stepping.newton_iterations < 1 || stepping.newton_iterations > 1000) {
    out << "newton_iterations must be a whole number in [1, 1000], got " << stepping.newton_iterations;
  } else if (!std::isfinite(stepping.cg_tolerance) || stepping.cg_tolerance < 1e-12 || stepping.cg_tolerance > 0.5) {
    out << "cg_tolerance must be a number in [1e-12, 0.5], got " << stepping.cg_tolerance;
  }
  return out.str();
}

}  // namespace drape
