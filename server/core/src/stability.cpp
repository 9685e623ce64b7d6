#include "drape/core/stability.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "lattice_kernel.hpp"

namespace drape {
namespace {

using Mat2 = Eigen::Matrix2d;

constexpr int kThetaSamples = 33;         // per axis over [0, pi]
constexpr double kStableRadius = 1.0 + 1e-12;  // |eigenvalue| allowed for rounding

double spectral_radius(const Mat2& m) {
  const double half_trace = 0.5 * m.trace();
  const double det = m.determinant();
  const double disc = half_trace * half_trace - det;
  if (disc < 0.0) return std::sqrt(det);  // complex pair: |lambda|^2 = det
  const double root = std::sqrt(disc);
  return std::max(std::abs(half_trace + root), std::abs(half_trace - root));
}

// sum_{k=0}^{n} z^k / k! + extra * z^(n+1) for the 2x2 matrix z = hA.
Mat2 taylor(const Mat2& z, int n, double extra) {
  Mat2 power = Mat2::Identity();  // z^k
  Mat2 sum = Mat2::Identity();
  double factorial = 1.0;
  for (int k = 1; k <= n; ++k) {
    power = power * z;
    factorial *= k;
    sum += power / factorial;
  }
  return sum + extra * (power * z);
}

// Explicit Euler in closed form: the eigenvalues lambda of A must satisfy |1 + h lambda| <= 1.
// Underdamped, |1 + h lambda|^2 = 1 - h gamma + h^2 omega^2, so h <= gamma / omega^2 (zero
// without damping); overdamped, h <= 2 / |lambda|_max.
double explicit_euler_limit(double omega, double gamma) {
  const double w2 = omega * omega;
  if (gamma * gamma < 4.0 * w2) return gamma / w2;
  const double fastest = 0.5 * gamma + std::sqrt(0.25 * gamma * gamma - w2);
  return fastest > 0.0 ? 2.0 / fastest : std::numeric_limits<double>::infinity();
}

}  // namespace

double amplification(Method method, double omega, double gamma, double h) {
  const double w2 = omega * omega;
  Mat2 a;
  a << 0.0, 1.0, -w2, -gamma;  // d/dt (x, v) = A (x, v)
  switch (method) {
    case Method::explicit_euler: return spectral_radius(Mat2::Identity() + h * a);
    case Method::symplectic_euler:
    case Method::velocity_verlet: {
      // Velocity Verlet reusing the last step's acceleration is leapfrog: on the state
      // (x, u = v_half of the previous step) it is exactly symplectic Euler, damping included.
      Mat2 m;  // v' = (1 - h gamma) v - h w2 x, x' = x + h v'
      m << 1.0 - h * h * w2, h * (1.0 - h * gamma), -h * w2, 1.0 - h * gamma;
      return spectral_radius(m);
    }
    case Method::rk4: return spectral_radius(taylor(h * a, 4, 0.0));
    case Method::dopri5:
      // Stability function of the 5th-order Dormand-Prince solution: sum_{k<=5} z^k/k! + z^6/600.
      return spectral_radius(taylor(h * a, 5, 1.0 / 600.0));
  }
  return 0.0;
}

StabilityEstimate estimate_stability(const ClothModel& model, Method method, double strain) {
  const double tension = std::max(0.0, strain) / (1.0 + std::max(0.0, strain));  // 1 - L0 / L
  // Damping common to every mode: global damping, viscous wind, and the aerodynamic wind's
  // normal damping c_a * (area per particle).
  double uniform_gamma = model.forces.damping;
  if (detail::has_viscous_wind(model)) uniform_gamma += model.forces.wind.coefficient;
  if (detail::has_aero(model)) uniform_gamma += model.forces.wind.coefficient * model.cell_u * model.cell_v;
  uniform_gamma /= model.mass;

  StabilityEstimate out;
  double best_lambda = -1.0;
  double h_limit = std::numeric_limits<double>::infinity();
  for (int a = 0; a < kThetaSamples; ++a) {
    for (int b = 0; b < kThetaSamples; ++b) {
      const double tx = kPi * a / (kThetaSamples - 1);
      const double ty = kPi * b / (kThetaSamples - 1);
      Mat3 k = Mat3::Zero();
      Mat3 c = Mat3::Zero();
      for (const SpringFamily& f : model.springs) {
        if (f.dj >= model.ny || std::abs(f.di) >= model.nx) continue;  // the family has no spring
        const Vec3 n = Vec3(f.di * model.cell_u, f.dj * model.cell_v, 0.0) / f.rest_length;
        const Mat3 along = n * n.transpose();
        const double phase = 2.0 * (1.0 - std::cos(tx * f.di + ty * f.dj));
        k += f.stiffness * phase * (along + tension * (Mat3::Identity() - along));
        c += f.damping * phase * along;
      }
      const Eigen::SelfAdjointEigenSolver<Mat3> eig(k);
      for (int e = 0; e < 3; ++e) {
        const double lambda = std::max(0.0, eig.eigenvalues()[e]);
        const Vec3 mode = eig.eigenvectors().col(e);
        const double omega = std::sqrt(lambda / model.mass);
        const double gamma = mode.dot(c * mode) / model.mass + uniform_gamma;
        if (lambda > best_lambda) {
          best_lambda = lambda;
          out.omega_max = omega;
          out.gamma_max = gamma;
        }
        if (method == Method::explicit_euler) {
          h_limit = std::min(h_limit, explicit_euler_limit(omega, gamma));
          continue;
        }
        if (std::isfinite(h_limit) && amplification(method, omega, gamma, h_limit) <= kStableRadius) continue;
        // Bisect for the largest stable h of this mode, below the current limit.
        double lo = 0.0;
        double hi = std::isfinite(h_limit) ? h_limit : 16.0 / std::max({omega, gamma, 1e-9});
        while (amplification(method, omega, gamma, hi) <= kStableRadius && hi < 1e6) hi *= 2.0;
        for (int it = 0; it < 100 && hi - lo > 1e-15 * hi; ++it) {
          const double mid = 0.5 * (lo + hi);
          (amplification(method, omega, gamma, mid) <= kStableRadius ? lo : hi) = mid;
        }
        h_limit = std::min(h_limit, lo);
      }
    }
  }
  out.stable_dt = std::isfinite(h_limit) ? h_limit : 0.0;
  return out;
}

}  // namespace drape
