#pragma once
// The narrow phase's geometry: closest points between a point and a triangle and between two
// segments, and a conservative certificate that two features moving linearly over a step never
// touch.

#include <array>

#include "drape/core/types.hpp"

namespace drape::detail {

// Closest points of a feature pair as weights on its four particles: the pair's separation is
//   s = sum_k w_k x_k,
// from the point on the second feature to the point on the first, with
//   point p and triangle (a, b, c):  w = (1, -u, -v, -w), u + v + w = 1, q = u a + v b + w c;
//   segments (a, b) and (c, d):      w = (1 - s, s, -(1 - t), -t).
// Its length is the features' distance.
struct Closest {
  std::array<double, 4> w{};
  double distance = 0.0;  // m
};

// Closest point of triangle (a, b, c) to p, by the region of the triangle p projects into
// (Ericson, Real-Time Collision Detection, 5.1.5).
Closest point_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

// Closest points of segments (a, b) and (c, d), parallel and degenerate ones included
// (Ericson, 5.1.9).
Closest segment_segment(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

enum class PairKind : unsigned char { point_triangle, edge_edge };

inline Closest closest(PairKind kind, const std::array<Vec3, 4>& x) {
  return kind == PairKind::point_triangle ? point_triangle(x[0], x[1], x[2], x[3])
                                          : segment_segment(x[0], x[1], x[2], x[3]);
}

// True only if features moving linearly from x0 to x1 (x(t) = x0 + t (x1 - x0), t in [0, 1])
// never touch; false means they may (a conservative answer, so that true is a guarantee).
//
// Two features can touch only when their four particles are coplanar, f(t) = 0 with
//   f(t) = det(x1 - x0, x2 - x0, x3 - x0)   (point x0 against triangle x1 x2 x3, or edge x0 x1
//                                            against edge x2 x3),
// a cubic in t. On an interval [t0, t1] the pair is certified apart when either
//  - f's Bernstein coefficients on the interval all have one sign, beyond a bound on their
//    rounding error: f then has no root there (the convex hull property), or
//  - the distance at the interval's middle exceeds gap + m (t1 - t0), where m bounds how far
//    either feature's points move relative to the mean motion of the four particles per unit t:
//    each moves by at most m (t1 - t0) / 2 from the middle, so the distance falls by at most
//    m (t1 - t0).
// Otherwise the interval is halved, down to 2^-kCertifyDepth; an uncertified piece there
// returns false. The margin `gap` > 0 (m) keeps the distance test clear of its rounding.
constexpr int kCertifyDepth = 10;
bool certify_apart(PairKind kind, const std::array<Vec3, 4>& x0, const std::array<Vec3, 4>& x1, double gap);

}  // namespace drape::detail
