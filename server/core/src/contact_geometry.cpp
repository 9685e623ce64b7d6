#include "contact_geometry.hpp"

#include <algorithm>
#include <cmath>

namespace drape::detail {
namespace {

Closest point_on(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, double u, double v, double w) {
  Closest out;
  out.w = {1.0, -u, -v, -w};
  out.distance = (p - (u * a + v * b + w * c)).norm();
  return out;
}

}  // namespace

Closest point_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return point_on(p, a, b, c, 1.0, 0.0, 0.0);  // vertex a
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return point_on(p, a, b, c, 0.0, 1.0, 0.0);  // vertex b
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {  // edge ab
    const double s = d1 / (d1 - d3);
    return point_on(p, a, b, c, 1.0 - s, s, 0.0);
  }
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return point_on(p, a, b, c, 0.0, 0.0, 1.0);  // vertex c
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {  // edge ac
    const double s = d2 / (d2 - d6);
    return point_on(p, a, b, c, 1.0 - s, 0.0, s);
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {  // edge bc
    const double s = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return point_on(p, a, b, c, 0.0, 1.0 - s, s);
  }
  const double denominator = va + vb + vc;
  if (!(denominator > 0.0)) {  // a degenerate triangle: the nearest of its edges
    Closest best = point_on(p, a, b, c, 1.0, 0.0, 0.0);
    for (const auto& [u, v, w] : {std::array<double, 3>{0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}}) {
      const Closest vertex = point_on(p, a, b, c, u, v, w);
      if (vertex.distance < best.distance) best = vertex;
    }
    return best;
  }
  const double v = vb / denominator, w = vc / denominator;  // inside the face
  return point_on(p, a, b, c, 1.0 - v - w, v, w);
}

Closest segment_segment(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  const Vec3 d1 = b - a, d2 = d - c, r = a - c;
  const double aa = d1.squaredNorm(), ee = d2.squaredNorm(), f = d2.dot(r);
  constexpr double kTiny = 1e-300;
  double s = 0.0, t = 0.0;
  if (aa <= kTiny && ee <= kTiny) {
    s = t = 0.0;
  } else if (aa <= kTiny) {
    t = std::clamp(f / ee, 0.0, 1.0);
  } else {
    const double cc = d1.dot(r);
    if (ee <= kTiny) {
      s = std::clamp(-cc / aa, 0.0, 1.0);
    } else {
      const double bb = d1.dot(d2);
      const double denominator = aa * ee - bb * bb;  // >= 0, zero for parallel segments
      s = denominator > 0.0 ? std::clamp((bb * f - cc * ee) / denominator, 0.0, 1.0) : 0.0;
      t = (bb * s + f) / ee;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-cc / aa, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((bb - cc) / aa, 0.0, 1.0);
      }
    }
  }
  Closest out;
  out.w = {1.0 - s, s, -(1.0 - t), -t};
  out.distance = ((a + s * d1) - (c + t * d2)).norm();
  return out;
}

namespace {

double det(const Vec3& a, const Vec3& b, const Vec3& c) { return a.dot(b.cross(c)); }

// f(t) = det(e1 + t g1, e2 + t g2, e3 + t g3) on [t0, t1] in Bernstein form, with a bound on
// the rounding error of its coefficients.
struct Cubic {
  std::array<double, 4> b{};  // Bernstein coefficients
  double error = 0.0;
  bool one_sign() const {
    const bool positive = b[0] > error && b[1] > error && b[2] > error && b[3] > error;
    const bool negative = b[0] < -error && b[1] < -error && b[2] < -error && b[3] < -error;
    return positive || negative;
  }
  // de Casteljau at the middle: the coefficients on each half.
  std::pair<Cubic, Cubic> halves() const {
    const double b01 = 0.5 * (b[0] + b[1]), b12 = 0.5 * (b[1] + b[2]), b23 = 0.5 * (b[2] + b[3]);
    const double b012 = 0.5 * (b01 + b12), b123 = 0.5 * (b12 + b23);
    const double mid = 0.5 * (b012 + b123);
    return {Cubic{{b[0], b01, b012, mid}, error}, Cubic{{mid, b123, b23, b[3]}, error}};
  }
};

Cubic coplanarity(const std::array<Vec3, 4>& x0, const std::array<Vec3, 4>& x1) {
  std::array<Vec3, 3> e, g;
  for (int k = 0; k < 3; ++k) {
    e[k] = x0[k + 1] - x0[0];
    g[k] = (x1[k + 1] - x1[0]) - e[k];
  }
  // Power basis f = a0 + a1 t + a2 t^2 + a3 t^3 by multilinearity of the determinant.
  const double a0 = det(e[0], e[1], e[2]);
  const double a1 = det(g[0], e[1], e[2]) + det(e[0], g[1], e[2]) + det(e[0], e[1], g[2]);
  const double a2 = det(g[0], g[1], e[2]) + det(g[0], e[1], g[2]) + det(e[0], g[1], g[2]);
  const double a3 = det(g[0], g[1], g[2]);
  Cubic f;
  f.b = {a0, a0 + a1 / 3.0, a0 + (2.0 * a1 + a2) / 3.0, a0 + a1 + a2 + a3};
  // Each term is a product of three lengths of at most L = max |e_k| + |g_k|; the sums above
  // round to within a few dozen ulps of 6 L^3.
  double length = 0.0;
  for (int k = 0; k < 3; ++k) length = std::max(length, e[k].norm() + g[k].norm());
  f.error = 1e-13 * length * length * length;
  return f;
}

struct Motion {
  const std::array<Vec3, 4>& x0;
  const std::array<Vec3, 4>& x1;
  PairKind kind;
  double gap;
  double m;  // bound on any particle's motion relative to the mean motion, per unit t (m)

  double distance_at(double t) const {
    std::array<Vec3, 4> x;
    for (int k = 0; k < 4; ++k) x[k] = x0[k] + t * (x1[k] - x0[k]);
    return closest(kind, x).distance;
  }

  bool apart(const Cubic& f, double t0, double t1, int depth) const {
    if (f.one_sign()) return true;
    const double t = 0.5 * (t0 + t1);
    if (distance_at(t) > gap + m * (t1 - t0)) return true;
    if (depth == kCertifyDepth) return false;
    const auto [left, right] = f.halves();
    return apart(left, t0, t, depth + 1) && apart(right, t, t1, depth + 1);
  }
};

}  // namespace

bool certify_apart(PairKind kind, const std::array<Vec3, 4>& x0, const std::array<Vec3, 4>& x1, double gap) {
  Vec3 mean = Vec3::Zero();
  for (int k = 0; k < 4; ++k) mean += 0.25 * (x1[k] - x0[k]);
  double m = 0.0;
  for (int k = 0; k < 4; ++k) m = std::max(m, (x1[k] - x0[k] - mean).norm());
  // A little more than m, for the rounding of the motion itself.
  const Motion motion{x0, x1, kind, gap, m * (1.0 + 1e-12)};
  return motion.apart(coplanarity(x0, x1), 0.0, 1.0, 0);
}

}  // namespace drape::detail
