#pragma once
// Time integration settings, chosen per scene at run time.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace drape {

enum class Method {
  explicit_euler,    // x += h v, v += h a(x, v)                      order 1, 1 evaluation
  symplectic_euler,  // v += h a(x, v), x += h v_new                  order 1, 1 evaluation
  velocity_verlet,   // half kick, drift, half kick                   order 2, 1 evaluation
  rk4,               // classic Runge-Kutta                           order 4, 4 evaluations
  dopri5,            // Dormand-Prince 5(4), adaptive step size       order 5, 6 evaluations
  // Implicit methods (implicit.hpp): each step solves its stage equation with Newton's method.
  backward_euler,     // v' = v + h a(x', v'), x' = x + h v'           order 1, damps every mode
  bdf2,               // two-step backward differentiation formula     order 2, damps stiff modes
  implicit_midpoint,  // x' = x + h v_m, v' = v + h a(x_m, v_m) at the midpoint  order 2, keeps energy
};
std::string_view method_name(Method method);
std::optional<Method> parse_method(std::string_view name);
const std::vector<Method>& all_methods();
int method_order(Method method);
// Whether the method solves a system of equations each step (unconditionally stable).
bool is_implicit(Method method);

// How the implicit methods' Newton iteration solves its linear systems A delta = -M r
// (implicit.hpp, lattice_system.hpp).
enum class LinearSolver {
  cholesky,  // sparse LDL^T, its ordering analysed once per lattice shape: exact (to round-off)
  cg,        // conjugate gradients on the projected (positive definite) A, Jacobi-preconditioned,
             // from delta = 0 until |A delta + M r| <= cg_tolerance |M r|: an inexact update
};
std::string_view linear_solver_name(LinearSolver solver);
std::optional<LinearSolver> parse_linear_solver(std::string_view name);
const std::vector<LinearSolver>& all_linear_solvers();

// How a frame of duration T is cut into steps: n = max(1, ceil(T / h)) equal steps of T / n,
// where h = dt with auto_dt off, and h = min(dt, safety * stable_dt) with it on (the default),
// stable_dt being the core's stable-step estimate for the cloth (see stability.hpp). A method
// unstable at every step (explicit Euler without damping) has stable_dt = 0 and gets h = dt.
// With substeps > 0 every frame is exactly that many equal steps instead, whatever dt says.
// dopri5 adapts its step to the tolerance instead, never above h. The implicit methods are
// stable at every step: with auto_dt their step is chosen by an error control instead
// (implicit.hpp), n = ceil(T / min(dt, h_err)) with h_err the smallest step the last frame's
// steps proposed for the tolerance (dt in a cloth's first frame, after a reset and after a
// change of method or tolerance), and a step whose estimated error exceeds the tolerance
// taken again as two halves, down to 1/16 of it.
struct Stepping {
  Method method = Method::rk4;
  double dt = 1.0 / 600.0;    // s, largest step, > 0
  bool auto_dt = true;        // keep every step under safety * stable_dt (implicit: error control)
  int substeps = 0;           // if > 0: exactly this many steps per frame
  double safety = 0.8;        // in (0, 1]
  double tolerance = 1e-6;    // dopri5: mixed absolute/relative error per step (m and m/s);
                              // implicit methods with auto_dt: the same of the positions (m)
  int max_substeps = 100000;  // cap on steps per frame: fixed-step methods then take larger
                              // steps (FrameReport::substeps_capped), dopri5 reports divergence
  // Implicit methods: Newton's iteration on the stage equation stops once every free particle's
  // position defect (its step's residual, as a position: implicit.hpp) is at most
  // newton_tolerance, or once an update moves no free particle by more; a step whose iteration
  // has not got there after newton_iterations iterations is retried as two half steps, and so
  // on down to 1/16 of it, before the cloth is declared diverged.
  // With newton_must_converge off, the iterate after newton_iterations iterations is taken
  // whatever its defect (never retried): with one iteration and cg at 1e-2, the linearised
  // backward Euler step of Baraff and Witkin (1998) as production solvers take it.
  double newton_tolerance = 1e-6;  // m, in [1e-12, 1e-1]
  int newton_iterations = 20;      // in [1, 1000]
  bool newton_must_converge = true;
  LinearSolver linear_solver = LinearSolver::cholesky;
  double cg_tolerance = 1e-3;  // cg: relative residual, in [1e-12, 0.5]
};

// Empty if valid, otherwise a readable reason.
std::string validate(const Stepping& stepping);

// Steps of exactly dt (s), not capped by the stable-step estimate: for convergence studies.
inline Stepping fixed_step(Method method, double dt) {
  Stepping s;
  s.method = method;
  s.dt = dt;
  s.auto_dt = false;
  return s;
}

// Makes s the production cloth solvers' step (Baraff and Witkin 1998; Blender): one Newton
// iteration taken as it is, its linear system solved by conjugate gradients stopped at a
// relative residual of 1e-2 (with backward Euler, the linearised backward Euler step).
inline void use_linearised_step(Stepping& s) {
  s.newton_iterations = 1;
  s.newton_must_converge = false;
  s.linear_solver = LinearSolver::cg;
  s.cg_tolerance = 1e-2;
}

}  // namespace drape
