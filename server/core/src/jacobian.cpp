#include "jacobian.hpp"

#include <algorithm>
#include <cmath>

#include "buckling.hpp"
#include "lattice_kernel.hpp"
#include "measure.hpp"

namespace drape::detail {
namespace {

void add_springs(const ClothModel& m, const Field3& x, const Field3* start, double beta, bool projected,
                 LatticeSystem& system) {
  const double beta2 = beta * beta;
  for_each_spring(m, [&](const SpringFamily& fam, int p, int q, double w) {
    const Vec3 d = (x.row(q) - x.row(p)).transpose().matrix();
    const double length = d.norm();
    if (!(length > 0.0)) return;  // no direction: the kernel gives it no force either
    const Vec3 n = d / length;
    double along, across;  // N/m: stiffness along the spring and across it
    if (start && !fam.buckles()) {
      // The discrete gradient f = s d_m (discrete_gradient.hpp), s = k (1 - L0 / L_mean),
      // L_mean = (|d0| + |2 d_m - d0|) / 2: df/dd_m = s I + k L0 / L_mean^2 d_m n1^T, taken with
      // the end's direction n1 as the midpoint's n.
      const Vec3 d0 = (start->row(q) - start->row(p)).transpose().matrix();
      const double mean = 0.5 * (d0.norm() + (2.0 * d - d0).norm());
      across = fam.stiffness * (1.0 - fam.rest_length / mean);
      along = across + fam.stiffness * fam.rest_length * length / (mean * mean);
    } else {
      const SpringTension t = spring_tension(fam, length);
      across = t.value / length;
      along = t.slope;
    }
    if (projected) {
      along = std::max(along, 0.0);
      across = std::max(across, 0.0);
    }
    const Mat3 parallel = n * n.transpose();
    const Mat3 block =
        w * (beta2 * (along * parallel + across * (Mat3::Identity() - parallel)) + beta * fam.damping * parallel);
    system.add_pair(p, q, block);
  });
}

void add_bending(const ClothModel& m, double beta, LatticeSystem& system) {
  static const double kB[3] = {1.0, -2.0, 1.0};
  for (int b = 0; b < kBendingFamilies; ++b) {
    const BendingFamily& fam = m.bending[b];
    if (!(fam.stiffness > 0.0)) continue;
    const double scale = beta * beta * fam.stiffness + beta * fam.damping;
    for (int j = 0; j + 2 * fam.dj < m.ny; ++j) {
      for (int i = 0; i + 2 * fam.di < m.nx; ++i) {
        const int p[3] = {m.index(i, j), m.index(i + fam.di, j + fam.dj), m.index(i + 2 * fam.di, j + 2 * fam.dj)};
        const double w = m.bending_weight(b, p[0]);
        if (w == 0.0) continue;
        for (int r = 0; r < 3; ++r) {
          for (int c = r; c < 3; ++c) system.add(p[r], p[c], (w * scale * kB[r] * kB[c]) * Mat3::Identity());
        }
      }
    }
  }
}

void add_aero(const ClothModel& m, const Field3& x, double beta, LatticeSystem& system) {
  if (!has_aero(m)) return;
  const double scale = beta * m.forces.wind.coefficient / 18.0;
  for (int j = 0; j + 1 < m.ny; ++j) {
    for (int i = 0; i + 1 < m.nx; ++i) {
      const double w = m.cut ? m.cut->cell[m.index(i, j)] : 1.0;
      if (w == 0.0) continue;
      // The quad's triangles as in aero_row: (p00, p10, p11) and (p00, p11, p01).
      const int quad[2][3] = {{m.index(i, j), m.index(i + 1, j), m.index(i + 1, j + 1)},
                              {m.index(i, j), m.index(i + 1, j + 1), m.index(i, j + 1)}};
      for (const auto& t : quad) {
        const Vec3 a = x.row(t[0]).transpose().matrix();
        const Vec3 normal = (x.row(t[1]).transpose().matrix() - a).cross(x.row(t[2]).transpose().matrix() - a);
        const double norm = normal.norm();
        if (!(norm > 0.0)) continue;
        const Mat3 block = (w * scale / norm) * normal * normal.transpose();
        for (int r = 0; r < 3; ++r) {
          for (int c = r; c < 3; ++c) system.add(t[r], t[c], block);
        }
      }
    }
  }
}

}  // namespace

void assemble_step_matrix(const ClothModel& m, const Field3& x, double beta, const Field3* discrete_gradient_start,
                          bool projected, LatticeSystem& system) {
  const double drag = m.forces.damping + viscous_coefficient(m);  // kg/s, per unit share
  for (int p = 0; p < m.particle_count(); ++p) {
    system.add(p, p, (m.particle_mass(p) + beta * drag * m.share(p)) * Mat3::Identity());
  }
  add_springs(m, x, discrete_gradient_start, beta, projected, system);
  add_bending(m, beta, system);
  add_aero(m, x, beta, system);
}

}  // namespace drape::detail
