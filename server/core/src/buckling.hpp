#pragma once
// The post-buckling response of a compressed structural spring (after Choi and Ko 2002, "Stable
// but responsive cloth": fabric gives way in compression at almost no load).
//
// A spring of rest length L0 stands for a strip of fabric w wide and L0 long, of bending
// rigidity B. Pushed end to end to a chord L < L0, the strip bends into a circular arc of length
// L0 through its ends: with theta half the arc's angle, L / L0 = sin(theta) / theta, and it
// stores E = 1/2 B w L0 kappa^2 at curvature kappa = 2 theta / L0. The force along the chord,
// F = dE/d(L0 - L), is then
//   F = (B w / L0^2) phi(y),   y = 1 - L / L0 in [0, 1],
//   phi = 4 theta^3 / (sin(theta) - theta cos(theta)),
// which starts at phi(0) = 12 (the arc's buckling load; Euler's for a pinned strut is pi^2) and
// grows to 4 pi^2 as the strip folds flat (y = 1). Drape uses it up to y = 1/2 (below), as a cubic
// in y fitted to the exact curve there with phi(0) = 12 and phi'(0) = 36/5 held exactly (the
// small-theta series phi = 12 (1 + theta^2 / 10), y = theta^2 / 6): within 0.12 %.
//
// The spring follows Hooke's law until its compression y reaches the onset y* at which the line
// k L0 y first meets the curve (B w / L0^2) phi(y), the curve up to y = kBuckledEnd = 1/2, and
// beyond that the curve's end value plus Hooke's law again, b phi(1/2) + k L0 (y - 1/2): a cell
// does not fold flat, because a spring that pushed with a bounded force down to zero length would
// let its particles pass through each other and turn its direction at no cost, which no explicit
// step survives. The force is continuous and conservative (detail::spring_energy). phi(y) / y
// falls on (0, 1/2], so the line meets the curve there only if k L0 >= 2 phi(1/2) b = 35.06 b,
// and such a spring is stiffer in Hooke's law than anywhere on the curve (phi' <= 16.64): past
// its onset it is softer along its length than the linear spring, and pushes less.

#include <algorithm>

namespace drape::detail {

// phi(y) as a polynomial: sum_k kPhi[k] y^k.
constexpr double kPhi[] = {12.0, 7.2, 4.252, 6.916};
constexpr int kPhiTerms = 4;

// phi(y), by Horner's rule (fitted for y in [0, kBuckledEnd]).
inline double buckled_force_factor(double y) { return kPhi[0] + y * (kPhi[1] + y * (kPhi[2] + y * kPhi[3])); }

// dphi/dy, by Horner's rule.
inline double buckled_force_slope(double y) { return kPhi[1] + y * (2.0 * kPhi[2] + y * 3.0 * kPhi[3]); }

// Phi(y) = integral of phi from 0 to y: the work of the buckled strip per B w / L0.
inline double buckled_energy_factor(double y) {
  double sum = 0.0;
  for (int k = kPhiTerms - 1; k >= 0; --k) sum = (sum + kPhi[k] / (k + 1)) * y;
  return sum;
}

// The compression past which the buckled curve gives way to Hooke's law again.
constexpr double kBuckledEnd = 0.5;

// The largest slope dphi/dy on [0, kBuckledEnd] (at its end: phi is convex): the buckled spring
// is at most kMostBuckledSlope B w / L0^3 stiff along its length.
constexpr double kMostBuckledSlope = 16.639;

// The compression y* in (0, kBuckledEnd] at which a spring of stiffness k (N/m) and rest length
// L0 (m) meets the buckled curve of load scale b = B w / L0^2 (N): the root of
// k L0 y - b phi(y), which is negative at y = 0 and, where it has a root on the interval, rising
// (k L0 >= 35.06 b > b phi'). Returns 1 (the spring never buckles) if the line is below the
// curve at kBuckledEnd, and so everywhere before it.
inline double buckling_onset(double stiffness, double rest_length, double load_scale) {
  const auto gap = [&](double y) { return stiffness * rest_length * y - load_scale * buckled_force_factor(y); };
  if (gap(kBuckledEnd) < 0.0) return 1.0;
  double lo = 0.0, hi = kBuckledEnd;
  for (int it = 0; it < 64; ++it) {
    const double mid = 0.5 * (lo + hi);
    (gap(mid) < 0.0 ? lo : hi) = mid;
  }
  return hi;
}

}  // namespace drape::detail
