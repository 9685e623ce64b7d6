#include "discrete_gradient.hpp"

#include <cmath>

#include "measure.hpp"

namespace drape::detail {
namespace {

// Below this |L1 - L0| / L0_rest the energy difference loses too many digits: the tangent
// T(L_mean) / L_mean, equal to s to second order in L1 - L0, is taken instead.
constexpr double kShortestChange = 1e-6;

// s of one spring (discrete_gradient.hpp), N/m.
double discrete_tension(const SpringFamily& fam, double start, double end) {
  const double mean = 0.5 * (start + end);
  if (!fam.buckles()) return fam.stiffness * (1.0 - fam.rest_length / mean);
  if (std::abs(end - start) < kShortestChange * fam.rest_length) return spring_tension(fam, mean).value / mean;
  return (spring_energy(fam, end) - spring_energy(fam, start)) / (0.5 * (end * end - start * start));
}

}  // namespace

void add_discrete_gradient(const ClothModel& m, const Field3& x_start, const Field3& x_mid, Field3& a) {
  for_each_spring(m, [&](const SpringFamily& fam, int p, int q, double w) {
    if (!(fam.stiffness > 0.0)) return;
    const Vec3 start = (x_start.row(q) - x_start.row(p)).transpose().matrix();
    const Vec3 mid = (x_mid.row(q) - x_mid.row(p)).transpose().matrix();
    const double mid_length = mid.norm();
    if (!(mid_length > 0.0)) return;  // the kernel gives it no force; nor does this
    const double start_length = start.norm();
    const double end_length = (2.0 * mid - start).norm();  // d1 = 2 d_m - d0
    const double midpoint = spring_tension(fam, mid_length).value / mid_length;
    const Vec3 f = (w * (discrete_tension(fam, start_length, end_length) - midpoint)) * mid;  // N, on p
    const double mp = m.particle_mass(p), mq = m.particle_mass(q);
    if (mp > 0.0) a.row(p) += (f / mp).transpose().array();
    if (mq > 0.0) a.row(q) -= (f / mq).transpose().array();
  });
}

}  // namespace drape::detail
