#include "drape/core/stability.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

#include "drape/core/accelerations.hpp"
#include "lattice_kernel.hpp"

namespace drape {
namespace {

// The estimate is written in plain scalar arithmetic (no Eigen products, which fuse
// multiply-adds on some CPUs) so that it, and every step count derived from it, is the same on
// every build.

// A 2x2 matrix [[a, b], [c, d]].
struct Mat2 {
  double a, b, c, d;
  static Mat2 identity() { return {1.0, 0.0, 0.0, 1.0}; }
  Mat2 operator*(const Mat2& o) const {
    return {a * o.a + b * o.c, a * o.b + b * o.d, c * o.a + d * o.c, c * o.b + d * o.d};
  }
  Mat2 operator+(const Mat2& o) const { return {a + o.a, b + o.b, c + o.c, d + o.d}; }
  Mat2 scaled(double s) const { return {s * a, s * b, s * c, s * d}; }
};

// The implicit methods' amplification uses Eigen (for reports: no step count depends on it,
// their estimate being unbounded).
Eigen::Matrix2d dense(const Mat2& m) { return (Eigen::Matrix2d() << m.a, m.b, m.c, m.d).finished(); }

// The largest |eigenvalue| of a square Eigen matrix.
template <class M>
double spectral_radius(const M& m) {
  return m.eigenvalues().cwiseAbs().maxCoeff();
}

constexpr int kThetaSamples = 33;              // per axis over [0, pi]
constexpr double kStableRadius = 1.0 + 1e-12;  // |eigenvalue| allowed for rounding

// Spectral radius of I + n, from the eigenvalues mu of n: one step of a small h is close to the
// identity, and forming its eigenvalues directly (from a trace and determinant near 1) would
// lose half the digits, enough to call a decaying mode growing (|1 + mu| = 1 + 1e-8 at
// h = 1e-9 s). disc = ((a - d) / 2)^2 + b c is the discriminant without that cancellation.
double radius_of_identity_plus(const Mat2& n) {
  const double half_trace = 0.5 * (n.a + n.d);
  const double half_difference = 0.5 * (n.a - n.d);
  const double disc = half_difference * half_difference + n.b * n.c;
  if (disc < 0.0) {  // mu = half_trace +- i sqrt(-disc): |1 + mu|^2 = (1 + half_trace)^2 - disc
    const double real = 1.0 + half_trace;
    return std::sqrt(real * real - disc);
  }
  const double root = std::sqrt(disc);
  return std::max(std::abs(1.0 + half_trace + root), std::abs(1.0 + half_trace - root));
}

// Spectral radius of I + n for a 3x3 matrix n (row-major), from the roots mu of its
// characteristic polynomial mu^3 - t mu^2 + c mu - d (t the trace, c the sum of the principal
// 2x2 minors, d the determinant), as above without forming I + n. With mu = y + t/3 the cubic
// is y^3 + p y + q = 0: three real roots (trigonometric form) when 4 p^3 + 27 q^2 < 0, else one
// real root (Cardano) and a complex pair, whose product is the real root's cofactor.
double radius_of_identity_plus(const double (&n)[3][3]) {
  const double t = n[0][0] + n[1][1] + n[2][2];
  const double c = n[0][0] * n[1][1] - n[0][1] * n[1][0] + n[0][0] * n[2][2] - n[0][2] * n[2][0] +
                   n[1][1] * n[2][2] - n[1][2] * n[2][1];
  const double d = n[0][0] * (n[1][1] * n[2][2] - n[1][2] * n[2][1]) -
                   n[0][1] * (n[1][0] * n[2][2] - n[1][2] * n[2][0]) +
                   n[0][2] * (n[1][0] * n[2][1] - n[1][1] * n[2][0]);
  const double shift = t / 3.0;
  const double p = c - t * t / 3.0;
  const double q = -2.0 * t * t * t / 27.0 + t * c / 3.0 - d;
  const double disc = 4.0 * p * p * p + 27.0 * q * q;
  if (disc < 0.0) {  // p < 0: y_k = 2 sqrt(-p/3) cos(phi - 2 pi k / 3)
    const double r = 2.0 * std::sqrt(-p / 3.0);
    const double phi = std::acos(std::clamp(3.0 * q / (p * r), -1.0, 1.0)) / 3.0;
    double most = 0.0;
    for (int k = 0; k < 3; ++k) most = std::max(most, std::abs(1.0 + shift + r * std::cos(phi - 2.0 * kPi * k / 3.0)));
    return most;
  }
  // One real root y0; the others solve y^2 + y0 y + (p + y0^2) = 0.
  const double root = std::sqrt(disc / 108.0);
  const double y0 = std::cbrt(-q / 2.0 + root) + std::cbrt(-q / 2.0 - root);
  const double real = 1.0 + shift - y0 / 2.0;         // 1 + mu of the pair: real part
  const double pair = p + y0 * y0 - y0 * y0 / 4.0;    // (imaginary part)^2, or minus (half the gap)^2
  const double pair_radius = pair >= 0.0 ? std::sqrt(real * real + pair)
                                         : std::max(std::abs(real + std::sqrt(-pair)), std::abs(real - std::sqrt(-pair)));
  return std::max(std::abs(1.0 + shift + y0), pair_radius);
}

// sum_{k=1}^{n} z^k / k! + extra * z^(n+1) for the 2x2 matrix z = hA: a Taylor stability
// function less its identity term.
Mat2 taylor_less_identity(const Mat2& z, int n, double extra) {
  Mat2 power = Mat2::identity();  // z^k
  Mat2 sum{0.0, 0.0, 0.0, 0.0};
  double factorial = 1.0;
  for (int k = 1; k <= n; ++k) {
    power = power * z;
    factorial *= k;
    sum = sum + power.scaled(1.0 / factorial);
  }
  return sum + (power * z).scaled(extra);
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

// A mode of the linearised lattice: omega^2 = lambda / m and its damping rate gamma.
struct Mode {
  double lambda;  // N/m
  double gamma;   // 1/s
};

}  // namespace

NormalMode highest_mode(const ClothSpec& spec) {
  const ClothModel m = make_cloth_model(spec);
  const Field3 x0 = initial_positions(spec);
  const Field3 v = Field3::Zero(x0.rows(), 3);
  const Eigen::Index n = x0.rows();
  // The masses m_p of the 3n coordinates (component c / n of particle c % n); an absent
  // particle's, which nothing moves or couples, taken as an inner one's.
  Eigen::VectorXd mass(3 * n);
  for (Eigen::Index c = 0; c < 3 * n; ++c) {
    const double share = m.share(static_cast<int>(c % n));
    mass(c) = m.mass * (share > 0.0 ? share : 1.0);
  }
  Eigen::MatrixXd k(3 * n, 3 * n);  // column c: -M d(a)/d(x_c)
  const double eps = 1e-7;          // m
  Field3 a_plus, a_minus;
  for (Eigen::Index col = 0; col < 3 * n; ++col) {
    Field3 x = x0;
    x(col % n, col / n) += eps;
    accelerations(m, x, v, a_plus);
    x(col % n, col / n) -= 2 * eps;
    accelerations(m, x, v, a_minus);
    const Field3 da = (a_plus - a_minus) / (2 * eps);
    k.col(col) = -mass.cwiseProduct(Eigen::Map<const Eigen::VectorXd>(da.data(), 3 * n));
  }
  // K y = omega^2 M y, as the symmetric M^-1/2 K M^-1/2 z = omega^2 z with y = M^-1/2 z.
  const Eigen::VectorXd root = mass.cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd scaled = root.asDiagonal() * (0.5 * (k + k.transpose())) * root.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(scaled);
  const Eigen::Index top = 3 * n - 1;  // eigenvalues come in increasing order
  NormalMode mode;
  mode.omega = std::sqrt(std::max(eigen.eigenvalues()(top), 0.0));
  const Eigen::VectorXd shape = root.cwiseProduct(eigen.eigenvectors().col(top)).normalized();
  mode.shape = Eigen::Map<const Field3>(shape.data(), n, 3);
  return mode;
}

double amplification(Method method, double omega, double gamma, double h) {
  const double w2 = omega * omega;
  const Mat2 hz = {0.0, h, -h * w2, -h * gamma};  // h A, with d/dt (x, v) = A (x, v)
  switch (method) {
    case Method::explicit_euler:
      return radius_of_identity_plus(hz);
    case Method::symplectic_euler:
      // v' = (1 - h gamma) v - h w2 x, x' = x + h v'.
      return radius_of_identity_plus({-h * h * w2, h * (1.0 - h * gamma), -h * w2, -h * gamma});
    case Method::velocity_verlet: {
      // On the state (x, v, a) with the carried a = -w2 x - gamma v_pred (see step_verlet):
      //   x' = x + h v + h^2/2 a,  a' = -w2 x' - gamma (v + h a),  v' = v + h/2 (a + a').
      // Undamped, a = -w2 x after one step and this is leapfrog: stable for omega h < 2.
      const double h2 = h * h;
      const double n[3][3] = {{0.0, h, h2 / 2.0},
                              {-h * w2 / 2.0, -h2 * w2 / 2.0 - h * gamma / 2.0, h / 2.0 - h2 * h * w2 / 4.0 - gamma * h2 / 2.0},
                              {-w2, -w2 * h - gamma, -w2 * h2 / 2.0 - gamma * h - 1.0}};
      return radius_of_identity_plus(n);
    }
    case Method::rk4:
      return radius_of_identity_plus(taylor_less_identity(hz, 4, 0.0));
    case Method::dopri5:
      // Stability function of the 5th-order Dormand-Prince solution: sum_{k<=5} z^k/k! + z^6/600.
      return radius_of_identity_plus(taylor_less_identity(hz, 5, 1.0 / 600.0));
    case Method::backward_euler:  // y' = (I - h A)^-1 y
      return spectral_radius((Eigen::Matrix2d::Identity() - dense(hz)).inverse());
    case Method::implicit_midpoint:  // y' = (I - h A / 2)^-1 (I + h A / 2) y
      return spectral_radius((Eigen::Matrix2d::Identity() - 0.5 * dense(hz)).inverse() *
                             (Eigen::Matrix2d::Identity() + 0.5 * dense(hz)));
    case Method::bdf2: {
      // Equal steps: (I - 2/3 h A) y' = 4/3 y - 1/3 y_prev, on the pair (y, y_prev).
      const Eigen::Matrix2d p = (Eigen::Matrix2d::Identity() - (2.0 / 3.0) * dense(hz)).inverse();
      Eigen::Matrix4d pair = Eigen::Matrix4d::Zero();
      pair.topLeftCorner<2, 2>() = (4.0 / 3.0) * p;
      pair.topRightCorner<2, 2>() = (-1.0 / 3.0) * p;
      pair.bottomLeftCorner<2, 2>() = Eigen::Matrix2d::Identity();
      return spectral_radius(pair);
    }
  }
  return 0.0;
}

StabilityEstimate estimate_stability(const ClothModel& model, Method method, double strain, Alignment alignment) {
  const double tension = std::max(0.0, strain) / (1.0 + std::max(0.0, strain));  // 1 - L0 / L
  // Damping common to every mode: global damping and viscous wind (per unit mass, the same rate on
  // every particle). The aerodynamic wind damps motion along the normal only, by at most c_a times
  // the area of wind triangles a particle carries per unit of its mass: it is credited to the
  // out-of-plane mode alone (where it is an upper bound; less damping never helps explicit Euler).
  // A triangle gives a third of its force to each vertex, so an inner particle carries a cell, as
  // it carries a cell's mass, and the rate credited is an inner particle's. Only the four corners
  // of a whole lumped cloth (and some particles of a cut one's rim) carry more per unit mass, up to
  // 4/3 where a cell's two triangles meet at a corner; the highest modes, spread over the lattice,
  // hardly feel them, and the random stress run of drape bench stability covers it.
  double uniform_gamma = model.forces.damping;
  if (detail::has_viscous_wind(model)) uniform_gamma += model.forces.wind.coefficient;
  uniform_gamma /= model.mass;
  const double normal_gamma =
      detail::has_aero(model) ? model.forces.wind.coefficient * model.cell_u * model.cell_v / model.mass : 0.0;

  StabilityEstimate out;
  double best_lambda = -1.0;
  double h_limit = std::numeric_limits<double>::infinity();
  // A buckled spring is far softer along its length than k, and less stiffness does not always
  // allow a longer step: it turns a damped mode's fast root towards -gamma (overdamped, the step
  // is then bounded by gamma alone). So a cloth whose springs can buckle is also analysed with
  // those springs' stiffness (and tension) taken out, their damping kept, and the smaller limit
  // holds.
  const bool can_buckle =
      std::any_of(model.springs.begin(), model.springs.end(), [](const SpringFamily& f) { return f.buckles(); });
  for (int pass = 0; pass < (can_buckle ? 2 : 1); ++pass) {
    const bool buckled = pass == 1;
    for (int a = 0; a < kThetaSamples; ++a) {
      for (int b = 0; b < kThetaSamples; ++b) {
        const double tx = kPi * a / (kThetaSamples - 1);
        const double ty = kPi * b / (kThetaSamples - 1);
        // Every spring lies in the cloth's plane, so K(theta) splits into an in-plane 2x2 block
        // [[kxx, kxy], [kxy, kyy]] and the out-of-plane stiffness kzz (tension only); C(theta)
        // has only the in-plane block.
        double kxx = 0.0, kxy = 0.0, kyy = 0.0, kzz = 0.0;
        double cxx = 0.0, cxy = 0.0, cyy = 0.0;
        for (const SpringFamily& f : model.springs) {
          if (f.dj >= model.ny || std::abs(f.di) >= model.nx) continue;  // the family has no spring
          const double nx = f.di * model.cell_u / f.rest_length;
          const double ny = f.dj * model.cell_v / f.rest_length;
          const double phase = 2.0 * (1.0 - std::cos(tx * f.di + ty * f.dj));
          // A spring that buckles is never stiffer along its length than k (buckling.hpp) and
          // pushes less than the linear spring across it, so the first pass takes k; the second
          // takes its stiffness out.
          const double k = (buckled && f.buckles() ? 0.0 : f.stiffness) * phase * alignment.stiffness;
          const double c = f.damping * phase * alignment.damping;
          // k (n n^T + tension (I - n n^T)) = k ((1 - tension) n n^T + tension I)
          kxx += k * ((1.0 - tension) * nx * nx + tension);
          kxy += k * (1.0 - tension) * nx * ny;
          kyy += k * ((1.0 - tension) * ny * ny + tension);
          kzz += k * tension;
          cxx += c * nx * nx;
          cxy += c * nx * ny;
          cyy += c * ny * ny;
        }
        // Bending (BendingFamily) is isotropic in space: the second difference D has the symbol
        // -2 (1 - cos(theta . d)), so it adds K (2 (1 - cos(theta . d)))^2 I to K(theta), and
        // c times the same to C(theta), out of the plane too. The shape does not align it.
        double bending_c = 0.0;
        for (const BendingFamily& bend : model.bending) {
          if (!(bend.stiffness > 0.0) || 2 * bend.di >= model.nx || 2 * bend.dj >= model.ny) continue;
          const double phase = 2.0 * (1.0 - std::cos(tx * bend.di + ty * bend.dj));
          kxx += bend.stiffness * phase * phase;
          kyy += bend.stiffness * phase * phase;
          kzz += bend.stiffness * phase * phase;
          bending_c += bend.damping * phase * phase;
        }
        cxx += bending_c;
        cyy += bending_c;
        // In-plane eigenpairs: lambda = mean +- radius, eigenvector (kxy, lambda - kxx) or, when
        // kxy = 0, the coordinate axes.
        const double mean = 0.5 * (kxx + kyy);
        const double radius = std::hypot(0.5 * (kxx - kyy), kxy);
        Mode modes[3];
        int count = 0;
        for (double lambda : {mean + radius, mean - radius}) {
          // Of the two expressions of the eigenvector, (kxy, lambda - kxx) and
          // (lambda - kyy, kxy), the longer one is the accurate one.
          double ex = kxy, ey = lambda - kxx;
          const double fx = lambda - kyy, fy = kxy;
          if (fx * fx + fy * fy > ex * ex + ey * ey) {
            ex = fx;
            ey = fy;
          }
          if (ex * ex + ey * ey == 0.0) {  // isotropic block: any direction, take the axes
            ex = 1.0;
            ey = 0.0;
          }
          const double norm2 = ex * ex + ey * ey;
          // Without the buckling springs' stiffness a mode may be overdamped, and its step is then
          // bounded by the damping along the most damped direction, which need not be the
          // stiffness block's eigenvector: the second pass takes the damping block's largest
          // eigenvalue for both in-plane modes.
          const double damping = buckled ? 0.5 * (cxx + cyy) + std::hypot(0.5 * (cxx - cyy), cxy)
                                         : (cxx * ex * ex + 2.0 * cxy * ex * ey + cyy * ey * ey) / norm2;
          modes[count++] = {std::max(0.0, lambda), damping / model.mass + uniform_gamma};
        }
        modes[count++] = {kzz, uniform_gamma + normal_gamma + bending_c / model.mass};
        for (const Mode& mode : modes) {
          const double omega = std::sqrt(mode.lambda / model.mass);
          if (mode.lambda > best_lambda) {
            best_lambda = mode.lambda;
            out.omega_max = omega;
            out.gamma_max = mode.gamma;
          }
          if (is_implicit(method)) continue;  // stable at every step
          if (method == Method::explicit_euler) {
            h_limit = std::min(h_limit, explicit_euler_limit(omega, mode.gamma));
            continue;
          }
          if (std::isfinite(h_limit) && amplification(method, omega, mode.gamma, h_limit) <= kStableRadius) continue;
          // Bisect for the largest stable h of this mode, below the current limit.
          double lo = 0.0;
          double hi = std::isfinite(h_limit) ? h_limit : 16.0 / std::max({omega, mode.gamma, 1e-9});
          while (amplification(method, omega, mode.gamma, hi) <= kStableRadius && hi < 1e6) hi *= 2.0;
          for (int it = 0; it < 100 && hi - lo > 1e-15 * hi; ++it) {
            const double mid = 0.5 * (lo + hi);
            (amplification(method, omega, mode.gamma, mid) <= kStableRadius ? lo : hi) = mid;
          }
          h_limit = std::min(h_limit, lo);
        }
      }
    }
  }
  out.stable_dt = is_implicit(method)      ? std::numeric_limits<double>::infinity()
                  : std::isfinite(h_limit) ? h_limit
                                           : 0.0;
  return out;
}

}  // namespace drape
