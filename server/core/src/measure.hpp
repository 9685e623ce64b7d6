#pragma once
// Whole-cloth measurements: energy, strain and bounds. Sums run row by row in row order.

#include <algorithm>
#include <cmath>
#include <limits>

#include "drape/core/cloth.hpp"
#include "drape/core/obstacle.hpp"
#include "drape/core/simulation.hpp"

namespace drape::detail {

// Calls f(family, p, q) for every spring p -> q of the lattice.
template <class F>
void for_each_spring(const ClothModel& m, F&& f) {
  for (const SpringFamily& fam : m.springs) {
    for (int j = 0; j + fam.dj < m.ny; ++j) {
      for (int i = std::max(0, -fam.di); i < m.nx - std::max(0, fam.di); ++i) {
        f(fam, m.index(i, j), m.index(i + fam.di, j + fam.dj));
      }
    }
  }
}

inline double spring_length(const Field3& x, int p, int q) { return (x.row(q) - x.row(p)).matrix().norm(); }

// E = sum 1/2 m |v|^2 + sum_springs 1/2 k (L - L0)^2 - sum m g . x
inline Energy energy(const ClothModel& m, const Field3& x, const Field3& v) {
  Energy e;
  e.kinetic = 0.5 * m.mass * v.square().sum();
  for_each_spring(m, [&](const SpringFamily& fam, int p, int q) {
    const double stretch = spring_length(x, p, q) - fam.rest_length;
    e.elastic += 0.5 * fam.stiffness * stretch * stretch;
  });
  for (int c = 0; c < 3; ++c) e.gravity -= m.mass * m.forces.gravity[c] * x.col(c).sum();
  return e;
}

// A characteristic energy of the cloth: kinetic + elastic + the work of lifting it by its own
// size, so that relative energy changes mean something even for a cloth starting at rest.
inline double energy_scale(const ClothModel& m, const Energy& e) {
  const double size = std::hypot(m.cell_u * (m.nx - 1), m.cell_v * (m.ny - 1));
  return e.kinetic + e.elastic + m.mass * m.particle_count() * m.forces.gravity.norm() * size + 1e-300;
}

// Largest |L - L0| / L0 over the structural springs starting in rows [row_begin, row_end)
// (all rows by default); NaN if any position they join is not finite.
inline double max_structural_strain(const ClothModel& m, const Field3& x, int row_begin = 0, int row_end = -1) {
  if (row_end < 0) row_end = m.ny;
  double worst = 0.0;
  bool finite = true;
  const double* px = x.col(0).data();
  const double* py = x.col(1).data();
  const double* pz = x.col(2).data();
  for (const SpringFamily& fam : m.springs) {
    if (fam.type != SpringType::structural) continue;
    const int offset = fam.dj * m.nx + fam.di;  // index of q minus index of p
    const double inv_rest = 1.0 / fam.rest_length;
    for (int j = row_begin; j < row_end && j + fam.dj < m.ny; ++j) {
      for (int p = j * m.nx; p < j * m.nx + m.nx - fam.di; ++p) {
        const double dx = px[p + offset] - px[p];
        const double dy = py[p + offset] - py[p];
        const double dz = pz[p + offset] - pz[p];
        const double strain = std::abs(std::sqrt(dx * dx + dy * dy + dz * dz) * inv_rest - 1.0);
        finite = finite && strain <= std::numeric_limits<double>::max();
        worst = std::max(worst, strain);
      }
    }
  }
  return finite ? worst : std::numeric_limits<double>::quiet_NaN();
}

inline Aabb bounds(const Field3& x) {
  Aabb box;
  box.lo = x.colwise().minCoeff().transpose().matrix();
  box.hi = x.colwise().maxCoeff().transpose().matrix();
  return box;
}

}  // namespace drape::detail
