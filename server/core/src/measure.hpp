#pragma once
// Whole-cloth measurements: energy, strain and bounds. Sums run row by row in row order.

#include <algorithm>
#include <cmath>
#include <limits>

#include "buckling.hpp"
#include "drape/core/cloth.hpp"
#include "drape/core/obstacle.hpp"
#include "drape/core/simulation.hpp"
#include "stepper.hpp"

namespace drape::detail {

// Calls f(family, p, q, w) for every spring p -> q of the cloth, of weight w (LatticeWeights).
template <class F>
void for_each_spring(const ClothModel& m, F&& f) {
  for (int k = 0; k < kSpringFamilies; ++k) {
    const SpringFamily& fam = m.springs[k];
    for (int j = 0; j + fam.dj < m.ny; ++j) {
      for (int i = std::max(0, -fam.di); i < m.nx - std::max(0, fam.di); ++i) {
        const double w = m.spring_weight(k, m.index(i, j));
        if (w != 0.0) f(fam, m.index(i, j), m.index(i + fam.di, j + fam.dj), w);
      }
    }
  }
}

inline double spring_length(const Field3& x, int p, int q) { return (x.row(q) - x.row(p)).matrix().norm(); }

// The energy stored in one spring at length L: 1/2 k (L - L0)^2, or, buckled past its onset
// (y = 1 - L / L0 > y*), the linear part up to y*, the buckled curve's work from y* to
// y_c = min(y, 1/2) and Hooke's law's beyond 1/2 (buckling.hpp):
//   1/2 k (L0 y*)^2 + b L0 (Phi(y_c) - Phi(y*)) + b phi(1/2) L0 z + 1/2 k (L0 z)^2,  z = y - y_c.
inline double spring_energy(const SpringFamily& fam, double length) {
  const double compression = 1.0 - length / fam.rest_length;
  if (fam.buckles() && compression > fam.buckling_onset) {
    const double onset_stretch = fam.rest_length * fam.buckling_onset;
    const double curve_end = std::min(compression, kBuckledEnd);
    const double beyond = fam.rest_length * (compression - curve_end);  // m
    return 0.5 * fam.stiffness * onset_stretch * onset_stretch +
           fam.buckling_load * fam.rest_length *
               (buckled_energy_factor(curve_end) - buckled_energy_factor(fam.buckling_onset)) +
           fam.buckling_load * buckled_force_factor(kBuckledEnd) * beyond + 0.5 * fam.stiffness * beyond * beyond;
  }
  const double stretch = length - fam.rest_length;
  return 0.5 * fam.stiffness * stretch * stretch;
}

// T(L) and T'(L) of a spring's elastic law (lattice_kernel.hpp's spring_row): Hooke's law
// T = k (L - L0); past the buckling onset y* (y = 1 - L / L0), T = -(b phi(y)) up to y = 1/2 and
// -(b phi(1/2) + k L0 (y - 1/2)) beyond, so T' = b phi'(y) / L0, then k.
struct SpringTension {
  double value;  // N
  double slope;  // N/m
};
inline SpringTension spring_tension(const SpringFamily& fam, double length) {
  const double compression = 1.0 - length / fam.rest_length;
  if (fam.buckles() && compression > fam.buckling_onset) {
    if (compression > kBuckledEnd) {
      return {-(fam.buckling_load * buckled_force_factor(kBuckledEnd) +
                fam.stiffness * fam.rest_length * (compression - kBuckledEnd)),
              fam.stiffness};
    }
    return {-fam.buckling_load * buckled_force_factor(compression),
            fam.buckling_load * buckled_force_slope(compression) / fam.rest_length};
  }
  return {fam.stiffness * (length - fam.rest_length), fam.stiffness};
}

// E = sum 1/2 m_p |v|^2 + sum_springs w spring_energy + sum_triples w 1/2 K |D|^2 - sum m_p g . x,
// w the elements' weights and m_p the particles' masses (LatticeWeights).
inline Energy energy(const ClothModel& m, const Field3& x, const Field3& v) {
  Energy e;
  if (m.weights) {
    const Eigen::Map<const Eigen::ArrayXd> share(m.weights->share.data(), m.particle_count());
    e.kinetic = 0.5 * m.mass * (share * v.square().rowwise().sum()).sum();
    e.gravity = -m.mass * (share * (x.matrix() * m.forces.gravity).array()).sum();
  } else {
    e.kinetic = 0.5 * m.mass * v.square().sum();
    for (int c = 0; c < 3; ++c) e.gravity -= m.mass * m.forces.gravity[c] * x.col(c).sum();
  }
  for_each_spring(m, [&](const SpringFamily& fam, int p, int q, double w) {
    e.elastic += w * spring_energy(fam, spring_length(x, p, q));
  });
  for (int b = 0; b < 2; ++b) {
    const BendingFamily& fam = m.bending[b];
    if (!(fam.stiffness > 0.0)) continue;
    for (int j = 0; j + 2 * fam.dj < m.ny; ++j) {
      for (int i = 0; i + 2 * fam.di < m.nx; ++i) {
        const int p0 = m.index(i, j), p1 = m.index(i + fam.di, j + fam.dj), p2 = m.index(i + 2 * fam.di, j + 2 * fam.dj);
        const double w = m.bending_weight(b, p0);
        if (w == 0.0) continue;
        e.elastic += w * 0.5 * fam.stiffness * (x.row(p2) - 2.0 * x.row(p1) + x.row(p0)).matrix().squaredNorm();
      }
    }
  }
  return e;
}

// The cloth's mass, kg.
inline double total_mass(const ClothModel& m) {
  if (!m.weights) return m.mass * m.particle_count();
  double shares = 0.0;
  for (double s : m.weights->share) shares += s;
  return m.mass * shares;
}

// A characteristic energy of the cloth: kinetic + elastic + the work of lifting it by its own
// size, so that relative energy changes mean something even for a cloth starting at rest.
inline double energy_scale(const ClothModel& m, const Energy& e) {
  const double size = std::hypot(m.cell_u * (m.nx - 1), m.cell_v * (m.ny - 1));
  return e.kinetic + e.elastic + total_mass(m) * m.forces.gravity.norm() * size + 1e-300;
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
  for (int k = 0; k < kSpringFamilies; ++k) {
    const SpringFamily& fam = m.springs[k];
    if (fam.type != SpringType::structural) continue;
    const int offset = fam.dj * m.nx + fam.di;  // index of q minus index of p
    const double inv_rest = 1.0 / fam.rest_length;
    // A cut cloth's springs that no kept cell carries count as unstrained.
    const double* weight = m.weights ? m.weights->spring[k].data() : nullptr;
    for (int j = row_begin; j < row_end && j + fam.dj < m.ny; ++j) {
      for (int p = j * m.nx; p < j * m.nx + m.nx - fam.di; ++p) {
        const double dx = px[p + offset] - px[p];
        const double dy = py[p + offset] - py[p];
        const double dz = pz[p + offset] - pz[p];
        double strain = std::abs(std::sqrt(dx * dx + dy * dy + dz * dz) * inv_rest - 1.0);
        if (weight && weight[p] == 0.0) strain = 0.0;
        finite = finite && strain <= std::numeric_limits<double>::max();
        worst = std::max(worst, strain);
      }
    }
  }
  return finite ? worst : std::numeric_limits<double>::quiet_NaN();
}

// An upper bound on the largest eigenvalue of the symmetric positive semidefinite 3x3 matrix
// [[a, d, e], [d, b, f], [e, f, c]], within 3 %, without trigonometry. It starts from the
// smaller of two upper bounds: Gershgorin's largest absolute row sum (exact for a matrix
// aligned with the axes, as a flat lattice at rest often is) and Wolkowicz-Styan's
// mean + sqrt(2) * deviation (exact for rank one, at most 4/3 of the eigenvalue for rank two).
// Newton's method on the characteristic polynomial p(l) = l^3 - t l^2 + s l - det then steps
// down. A step is taken only if it lands where l >= t/3, p(l) >= 0 and p'(l) > 0, which together
// put l at or above the largest root (on [l3, l2], where p >= 0 too, p' > 0 only left of the
// local maximum, which lies below the inflection point t/3); so a step that rounding noise near
// a double root would throw below the root is refused. Newton converges quadratically on a
// simple root and by (2l - r) / (3l - r) on a double root r, so four steps take 4/3 to 1.027.
// A fixed count and a guarded update, so that the loop over particles vectorises.
inline double largest_eigenvalue_bound(double a, double b, double c, double d, double e, double f) {
  const double t = a + b + c;                                      // trace
  const double s = a * b + b * c + c * a - d * d - e * e - f * f;  // sum of the principal 2x2 minors
  const double det = a * (b * c - f * f) - d * (d * c - f * e) + e * (d * f - b * e);
  const double mean = t / 3.0;
  const double square_trace = a * a + b * b + c * c + 2.0 * (d * d + e * e + f * f);  // trace of A^2
  const double styan = mean + std::sqrt(2.0 * std::max(0.0, square_trace / 3.0 - mean * mean));
  const double gershgorin = std::max({a + std::abs(d) + std::abs(e), b + std::abs(d) + std::abs(f),
                                      c + std::abs(e) + std::abs(f)});
  const auto p = [&](double l) { return ((l - t) * l + s) * l - det; };
  const auto slope = [&](double l) { return (3.0 * l - 2.0 * t) * l + s; };
  double l = std::min(styan, gershgorin);
#pragma GCC unroll 4
  for (int it = 0; it < 4; ++it) {
    const double g = slope(l);
    const double next = l - p(l) / (g > 0.0 ? g : 1.0);  // computed always, so that nothing branches
    l = g > 0.0 && next >= mean && p(next) >= 0.0 && slope(next) > 0.0 ? next : l;
  }
  return l;
}

// How the springs meeting at a particle combine: the largest over the free particles of rows
// [row_begin, row_end) of the largest eigenvalue (bounded above within a few percent) of
//   sum_s k_s e_s e_s^T  (N/m)   and   sum_s c_s e_s e_s^T  (N s/m),
// e_s the unit direction of each spring s at the particle, in the shape x, k_s and c_s weighted
// (LatticeWeights) and divided by the particle's share (so that the load measures
// acceleration per displacement, times the mass of an inner particle). On a flat lattice the
// structural springs are orthogonal and these are 2 k; when shear folds the two directions onto
// one they reach 4 k: the lattice is stiffer, and damps faster, than its rest shape (see
// Alignment in stability.hpp). Pinned particles do not count: their motion is prescribed, and
// the stiffness matrix of the free ones is bounded by twice the largest load of a free particle.
// Every spring is visited from both ends, so rows are independent; a row is taken in chunks of
// kLoadChunk particles whose sums stay in cache.
struct SpringLoad {
  double stiffness = 0.0;  // N/m
  double damping = 0.0;    // N s/m
};
constexpr int kLoadChunk = 64;
inline SpringLoad max_spring_load(const ClothModel& m, const Field3& x, const FreeSpans& free, int row_begin = 0,
                                  int row_end = -1) {
  if (row_end < 0) row_end = m.ny;
  const int nx = m.nx;
  const double* px = x.col(0).data();
  const double* py = x.col(1).data();
  const double* pz = x.col(2).data();
  SpringLoad most;
  for (int j = row_begin; j < row_end; ++j) {
    for (int i0 = 0; i0 < nx; i0 += kLoadChunk) {
      const int i1 = std::min(nx, i0 + kLoadChunk);
      double k[6][kLoadChunk] = {}, c[6][kLoadChunk] = {};  // xx yy zz xy xz yz, of particles i0 + n
      for (int family = 0; family < kSpringFamilies; ++family) {
        const SpringFamily& fam = m.springs[family];
        for (int side = -1; side <= 1; side += 2) {
          const int di = side * fam.di, jq = j + side * fam.dj;
          if (jq < 0 || jq >= m.ny) continue;
          const int lo = std::max(i0, -di), hi = std::min(i1, nx - di);  // i and i + di in the row
          const double* __restrict xp = px + static_cast<long>(j) * nx;
          const double* __restrict yp = py + static_cast<long>(j) * nx;
          const double* __restrict zp = pz + static_cast<long>(j) * nx;
          const double* __restrict xq = px + static_cast<long>(jq) * nx + di;
          const double* __restrict yq = py + static_cast<long>(jq) * nx + di;
          const double* __restrict zq = pz + static_cast<long>(jq) * nx + di;
          const double kf = fam.stiffness, cf = fam.damping;
          // The weight of the spring between p = (i, j) and q = (i + di, jq), which starts at p
          // (side +1) or q (LatticeWeights).
          const double* weight = m.weights ? m.weights->spring[family].data() +
                                                 static_cast<long>(side > 0 ? j : jq) * nx + (side > 0 ? 0 : di)
                                           : nullptr;
          for (int i = lo; i < hi; ++i) {
            const double dx = xq[i] - xp[i], dy = yq[i] - yp[i], dz = zq[i] - zp[i];
            const double length2 = dx * dx + dy * dy + dz * dz;
            // e e^T = d d^T / |d|^2; none for |d| = 0 or a spring the cut leaves out
            const double w = length2 > 0.0 ? (weight ? weight[i] : 1.0) / length2 : 0.0;
            const double outer[6] = {dx * dx * w, dy * dy * w, dz * dz * w, dx * dy * w, dx * dz * w, dy * dz * w};
            for (int r = 0; r < 6; ++r) {
              k[r][i - i0] += kf * outer[r];
              c[r][i - i0] += cf * outer[r];
            }
          }
        }
      }
      double k_top[kLoadChunk], c_top[kLoadChunk];  // the bounds, in a loop of its own that vectorises
      for (int n = 0; n < i1 - i0; ++n) {
        k_top[n] = largest_eigenvalue_bound(k[0][n], k[1][n], k[2][n], k[3][n], k[4][n], k[5][n]);
        c_top[n] = largest_eigenvalue_bound(c[0][n], c[1][n], c[2][n], c[3][n], c[4][n], c[5][n]);
      }
      if (m.weights) {  // per unit of an inner particle's mass: the load over the share
        const double* inverse_share = m.weights->inverse_share.data() + static_cast<long>(j) * nx + i0;
        for (int n = 0; n < i1 - i0; ++n) {
          k_top[n] *= inverse_share[n];
          c_top[n] *= inverse_share[n];
        }
      }
      free.for_row(j, [&](int lo, int hi) {
        for (int i = std::max(lo, i0); i < std::min(hi, i1); ++i) {
          most.stiffness = std::max(most.stiffness, k_top[i - i0]);
          most.damping = std::max(most.damping, c_top[i - i0]);
        }
      });
    }
  }
  return most;
}

// The lattice of the model in its rest shape: particle (i, j) at (i cell_u, j cell_v, 0), m.
inline Field3 rest_lattice(const ClothModel& m) {
  Field3 x = Field3::Zero(m.particle_count(), 3);
  for (int j = 0; j < m.ny; ++j) {
    for (int i = 0; i < m.nx; ++i) {
      x(m.index(i, j), 0) = i * m.cell_u;
      x(m.index(i, j), 1) = j * m.cell_v;
    }
  }
  return x;
}

// The box of the cloth's (present) particles of rows [row_begin, row_end), all rows by default.
inline Aabb bounds(const ClothModel& m, const Field3& x, int row_begin = 0, int row_end = -1) {
  if (row_end < 0) row_end = m.ny;
  const Eigen::Index first = static_cast<Eigen::Index>(row_begin) * m.nx;
  const Eigen::Index count = static_cast<Eigen::Index>(row_end - row_begin) * m.nx;
  Aabb box;
  if (!m.cut) {
    for (int c = 0; c < 3; ++c) {
      box.lo[c] = x.col(c).segment(first, count).minCoeff();
      box.hi[c] = x.col(c).segment(first, count).maxCoeff();
    }
    return box;
  }
  for (Eigen::Index p = first; p < first + count; ++p) {
    if (!m.cut->present(static_cast<int>(p))) continue;
    box.lo = box.lo.cwiseMin(x.row(p).matrix().transpose());
    box.hi = box.hi.cwiseMax(x.row(p).matrix().transpose());
  }
  return box;
}

}  // namespace drape::detail
