#pragma once
// The force kernel: accelerations of a cloth lattice, one row at a time.
//
// Every force element (a spring, or a triangle of the aerodynamic wind model) is owned by its
// lowest lattice row j and touches rows j .. j+2 at most. Streaming rows upwards, row j first
// computes the elements it owns into a ring of three row buffers, then sums, for each of its
// particles, the elements it owns and those owned by rows j-1 and j-2 (still in the ring).
// The sum for a particle always runs over the same elements in the same order, so a band of
// rows computed by another thread, or in another order, gives bit-identical results. A band
// starting at row r0 first recomputes the elements of rows r0-2 and r0-1 that reach into it.
//
// Ring rows are padded with zeros on both sides and hold zeros where a family has no spring,
// so the sum over all families is one loop over the whole row with no bounds cases.

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <vector>

#include "buckling.hpp"
#include "drape/core/cloth.hpp"
#include "drape/core/types.hpp"

namespace drape::detail {

constexpr int kRingDepth = 3;      // element rows j-2, j-1, j
constexpr int kAeroTriangles = 2;  // per lattice quad
constexpr int kBendingFamilies = 2;  // along u, along v
constexpr int kPad = 8;            // zero guard entries each side of a ring row (|di| <= 2); one
                                   // cache line, so that every row starts on a 64-byte boundary
constexpr int kLine = 8;           // doubles per 64-byte cache line

// A zero-initialised array of doubles starting on a cache line, so that the vector loads and
// stores of the row loops never straddle two lines.
class AlignedBuffer {
 public:
  void assign(std::size_t count) {
    const std::size_t bytes = (count * sizeof(double) + 63) / 64 * 64;
    m_data.reset(static_cast<double*>(std::aligned_alloc(64, bytes)));
    std::fill(m_data.get(), m_data.get() + count, 0.0);
  }
  double* data() { return m_data.get(); }

 private:
  struct Free {
    void operator()(double* p) const { std::free(p); }
  };
  std::unique_ptr<double, Free> m_data;
};

// Row stride, in doubles, for rows of nx entries plus guards: a whole number of cache lines.
inline int padded_stride(int nx) { return (nx + 2 * kPad + kLine - 1) / kLine * kLine; }

// Where row j of a 3-component field lives: base[c] + (j & mask) * stride. A whole field has
// mask = -1 (all rows); a ring of 2^k rows has mask = 2^k - 1.
struct RowSource {
  const double* base[3];
  long stride;
  int mask;
  const double* row(int c, int j) const { return base[c] + static_cast<long>(j & mask) * stride; }
};
inline RowSource rows_of(const Field3& f, int nx) {
  return {{f.col(0).data(), f.col(1).data(), f.col(2).data()}, nx, -1};
}

// Raw pointers to the three components of a whole field.
struct MutableFieldView {
  double* c[3];
};
inline MutableFieldView mutable_view(Field3& f) { return {{f.col(0).data(), f.col(1).data(), f.col(2).data()}}; }

// Row buffers of one task for one evaluation stream, allocated once for a lattice width nx.
class KernelScratch {
 public:
  void resize(int nx) {
    m_nx = nx;
    m_stride = padded_stride(nx);
    m_storage.assign(static_cast<std::size_t>(kLumpedRows + 2) * m_stride);
    for (int edge = 0; edge < 2; ++edge) {
      double* r = row(kLumpedRows + edge);
      std::fill_n(r, nx, edge ? 2.0 : 1.0);
      r[0] = r[nx - 1] = edge ? 4.0 : 2.0;
    }
  }
  int nx() const { return m_nx; }
  // Force on the first particle of family f's spring starting at (i, j), for slot = j % 3.
  double* spring(int slot, int family, int comp) { return row((slot * kSpringFamilies + family) * 3 + comp); }
  // Force on each vertex of triangle t of quad (i, j).
  double* aero(int slot, int triangle, int comp) {
    return row(kRingDepth * kSpringFamilies * 3 + (slot * kAeroTriangles + triangle) * 3 + comp);
  }
  // K D + c dD/dt of bending family b's triple starting at (i, j).
  double* bending(int slot, int family, int comp) {
    return row(kRingDepth * (kSpringFamilies + kAeroTriangles) * 3 + (slot * kBendingFamilies + family) * 3 + comp);
  }
  const double* zeros() { return row(kElementRows); }
  double* accel(int comp) { return row(kAccelRows + comp); }
  // A whole lumped cloth's 1 / share along an inner row (2, 1, ..., 1, 2) and along its first
  // or last (4, 2, ..., 2, 4).
  const double* lumped_row(bool edge) { return row(kLumpedRows + (edge ? 1 : 0)); }

 private:
  // The rows after the element rings: a row of zeros, the three acceleration rows, the two
  // lumped patterns.
  static constexpr int kElementRows = kRingDepth * (kSpringFamilies + kAeroTriangles + kBendingFamilies) * 3;
  static constexpr int kAccelRows = kElementRows + 1;
  static constexpr int kLumpedRows = kAccelRows + 3;
  double* row(int k) { return m_storage.data() + static_cast<std::size_t>(k) * m_stride + kPad; }
  int m_nx = 0;
  int m_stride = 0;
  AlignedBuffer m_storage;
};

// The force law of a pass over a row of springs: Hooke's law; Hooke's law, noting whether some
// spring is past its buckling onset; or the buckling law.
enum class SpringLaw { hooke, hooke_noting_onset, buckling };

// Springs of one family starting in row j, i in [lo, hi): force on the first particle,
//   f = s d,  d = x_q - x_p,  L = |d|,  s = (k (L - L0) + c (v_q - v_p) . d / L) / L,
// where, by the buckling law, a spring compressed past its onset, y = 1 - L / L0 > y*, has
// -(b phi(min(y, 1/2)) + k L0 max(0, y - 1/2)) in place of k (L - L0) (buckling.hpp). Undamped
// springs (kDamped false, c = 0) read no velocities. A cut cloth's springs (kCut) are weighted
// by weight[i] (LatticeWeights). Returns whether some spring is past its onset
// (hooke_noting_onset; false otherwise).
template <bool kDamped, SpringLaw kLaw, bool kCut>
bool spring_row(const SpringFamily& fam, const RowSource& x, const RowSource& v, int j, int lo, int hi,
                const double* __restrict weight, double* __restrict fx, double* __restrict fy, double* __restrict fz) {
  const double* __restrict xpx = x.row(0, j);
  const double* __restrict xpy = x.row(1, j);
  const double* __restrict xpz = x.row(2, j);
  const double* __restrict xqx = x.row(0, j + fam.dj) + fam.di;
  const double* __restrict xqy = x.row(1, j + fam.dj) + fam.di;
  const double* __restrict xqz = x.row(2, j + fam.dj) + fam.di;
  const double* __restrict vpx = v.row(0, j);
  const double* __restrict vpy = v.row(1, j);
  const double* __restrict vpz = v.row(2, j);
  const double* __restrict vqx = v.row(0, j + fam.dj) + fam.di;
  const double* __restrict vqy = v.row(1, j + fam.dj) + fam.di;
  const double* __restrict vqz = v.row(2, j + fam.dj) + fam.di;
  const double k = fam.stiffness;
  const double c = fam.damping;
  const double rest = fam.rest_length;
  const double inv_rest = 1.0 / rest;
  const double load = fam.buckling_load;
  const double onset = fam.buckling_onset;
  int past_onset = 0;
  for (int i = lo; i < hi; ++i) {
    const double dx = xqx[i] - xpx[i];
    const double dy = xqy[i] - xpy[i];
    const double dz = xqz[i] - xpz[i];
    const double length = std::sqrt(dx * dx + dy * dy + dz * dz);
    // A zero-length spring has no direction: it exerts no force (never happens in a healthy cloth).
    const double inv_length = length > 0.0 ? 1.0 / length : 0.0;
    double tension = k * (length - rest);  // N
    const double compression = 1.0 - length * inv_rest;
    if constexpr (kLaw == SpringLaw::hooke_noting_onset) past_onset |= static_cast<int>(compression > onset);
    if constexpr (kLaw == SpringLaw::buckling) {
      const double beyond = std::max(0.0, compression - kBuckledEnd);
      const double buckled = -(load * buckled_force_factor(compression - beyond) + k * rest * beyond);
      tension = compression > onset ? buckled : tension;
    }
    if constexpr (kDamped) {
      const double closing = (vqx[i] - vpx[i]) * dx + (vqy[i] - vpy[i]) * dy + (vqz[i] - vpz[i]) * dz;
      tension += c * closing * inv_length;
    }
    double s = tension * inv_length;
    if constexpr (kCut) s *= weight[i];
    fx[i] = s * dx;
    fy[i] = s * dy;
    fz[i] = s * dz;
  }
  return past_onset != 0;
}

// A row of a family that can buckle: Hooke's law first, and only if some spring of the row is
// past its onset the row again with the buckling law (which gives every other spring the same
// force, bit for bit): most rows of a cloth are not compressed, and skip the curve's cost.
template <bool kDamped, bool kCut>
void buckling_spring_row(const SpringFamily& fam, const RowSource& x, const RowSource& v, int j, int lo, int hi,
                         const double* weight, double* fx, double* fy, double* fz) {
  if (spring_row<kDamped, SpringLaw::hooke_noting_onset, kCut>(fam, x, v, j, lo, hi, weight, fx, fy, fz)) {
    spring_row<kDamped, SpringLaw::buckling, kCut>(fam, x, v, j, lo, hi, weight, fx, fy, fz);
  }
}

// One family's springs of row j, by its law.
template <bool kDamped, bool kCut>
void family_row(const SpringFamily& fam, const RowSource& x, const RowSource& v, int j, int lo, int hi,
                const double* weight, double* fx, double* fy, double* fz) {
  if (fam.buckles()) {
    buckling_spring_row<kDamped, kCut>(fam, x, v, j, lo, hi, weight, fx, fy, fz);
  } else {
    spring_row<kDamped, SpringLaw::hooke, kCut>(fam, x, v, j, lo, hi, weight, fx, fy, fz);
  }
}

// Bending triples of one family starting in row j, i in [0, hi): with
//   D = x_p2 - 2 x_p1 + x_p0  (p_k = (i + k di, j + k dj)),  g = K D + c dD/dt,
// the force is -g on p0 and p2 and +2 g on p1 (BendingFamily). Undamped (kDamped false): no
// velocities read. A cut cloth's triples (kCut) are weighted by weight[i] (LatticeWeights).
template <bool kDamped, bool kCut>
void bending_row(const BendingFamily& fam, const RowSource& x, const RowSource& v, int j, int hi,
                 const double* __restrict weight, KernelScratch& s, int slot, int family) {
  const double k = fam.stiffness;
  const double c = fam.damping;
  for (int comp = 0; comp < 3; ++comp) {
    const double* __restrict x0 = x.row(comp, j);
    const double* __restrict x1 = x.row(comp, j + fam.dj) + fam.di;
    const double* __restrict x2 = x.row(comp, j + 2 * fam.dj) + 2 * fam.di;
    const double* __restrict v0 = v.row(comp, j);
    const double* __restrict v1 = v.row(comp, j + fam.dj) + fam.di;
    const double* __restrict v2 = v.row(comp, j + 2 * fam.dj) + 2 * fam.di;
    double* __restrict g = s.bending(slot, family, comp);
    for (int i = 0; i < hi; ++i) {
      double out = k * ((x2[i] - x1[i]) - (x1[i] - x0[i]));
      if constexpr (kDamped) out += c * ((v2[i] - v1[i]) - (v1[i] - v0[i]));
      if constexpr (kCut) out *= weight[i];
      g[i] = out;
    }
  }
}

// Aerodynamic wind on the two triangles of each quad (i, j), i in [0, nx-1):
//   A = (p00, p10, p11), B = (p00, p11, p01),  N = (b - a) x (c - a) = 2 area * n,
//   F = c_a area ((u - v_tri) . n) n = c_a ((u - v_tri) . N) N / (2 |N|), a third per vertex.
// u = wind velocity (m/s), c_a = coefficient (kg/(m^2 s)). A cut cloth's quads (kCut) are
// weighted by weight[i] (their cells', LatticeCut::cell).
template <bool kCut>
void aero_row(const Vec3& wind_velocity, double coefficient, const RowSource& x, const RowSource& v, int nx, int j,
              const double* __restrict weight, KernelScratch& s, int slot) {
  const double third_coefficient = coefficient / 6.0;  // c_a / (2 * 3 vertices)
  for (int t = 0; t < kAeroTriangles; ++t) {
    double* __restrict fx = s.aero(slot, t, 0);
    double* __restrict fy = s.aero(slot, t, 1);
    double* __restrict fz = s.aero(slot, t, 2);
    // Vertices as (row, column offset): A = (j,0) (j,1) (j+1,1); B = (j,0) (j+1,1) (j+1,0).
    const int b_row = t == 0 ? j : j + 1;
    const int c_row = j + 1;
    const int c_shift = t == 0 ? 1 : 0;
    const double* ax[3] = {x.row(0, j), x.row(1, j), x.row(2, j)};
    const double* av[3] = {v.row(0, j), v.row(1, j), v.row(2, j)};
    const double* bx[3] = {x.row(0, b_row) + 1, x.row(1, b_row) + 1, x.row(2, b_row) + 1};
    const double* bv[3] = {v.row(0, b_row) + 1, v.row(1, b_row) + 1, v.row(2, b_row) + 1};
    const double* cx[3] = {x.row(0, c_row) + c_shift, x.row(1, c_row) + c_shift, x.row(2, c_row) + c_shift};
    const double* cv[3] = {v.row(0, c_row) + c_shift, v.row(1, c_row) + c_shift, v.row(2, c_row) + c_shift};
    for (int i = 0; i < nx - 1; ++i) {
      const double ex = bx[0][i] - ax[0][i], ey = bx[1][i] - ax[1][i], ez = bx[2][i] - ax[2][i];
      const double gx = cx[0][i] - ax[0][i], gy = cx[1][i] - ax[1][i], gz = cx[2][i] - ax[2][i];
      const double nxv = ey * gz - ez * gy;
      const double nyv = ez * gx - ex * gz;
      const double nzv = ex * gy - ey * gx;
      const double norm = std::sqrt(nxv * nxv + nyv * nyv + nzv * nzv);
      const double ux = wind_velocity.x() - (av[0][i] + bv[0][i] + cv[0][i]) / 3.0;
      const double uy = wind_velocity.y() - (av[1][i] + bv[1][i] + cv[1][i]) / 3.0;
      const double uz = wind_velocity.z() - (av[2][i] + bv[2][i] + cv[2][i]) / 3.0;
      const double flux = ux * nxv + uy * nyv + uz * nzv;
      double scale = norm > 0.0 ? third_coefficient * flux / norm : 0.0;
      if constexpr (kCut) scale *= weight[i];
      fx[i] = scale * nxv;
      fy[i] = scale * nyv;
      fz[i] = scale * nzv;
    }
  }
}

// Whether the model has each wind term, and whether the kernel runs its pass: always, when the
// skip of inactive terms is off (the pass then adds zero forces).
inline bool has_aero(const ClothModel& m) {
  return m.forces.wind.model == WindModel::aerodynamic && m.forces.wind.coefficient > 0.0;
}
inline bool has_viscous_wind(const ClothModel& m) {
  return m.forces.wind.model == WindModel::viscous && m.forces.wind.coefficient > 0.0;
}
inline bool runs_aero(const ClothModel& m) { return has_aero(m) || !m.skip_inactive_terms; }
inline bool runs_viscous_wind(const ClothModel& m) { return has_viscous_wind(m) || !m.skip_inactive_terms; }
inline bool runs_wind(const ClothModel& m) { return runs_aero(m) || runs_viscous_wind(m); }
inline double aero_coefficient(const ClothModel& m) { return has_aero(m) ? m.forces.wind.coefficient : 0.0; }
inline double viscous_coefficient(const ClothModel& m) {
  return has_viscous_wind(m) ? m.forces.wind.coefficient : 0.0;
}
// A spring family of zero stiffness and damping, and a bending family of zero stiffness, is left
// out of the kernel (a fabric has no flex springs; the seed's model no bending): its element
// rows are not computed and the sums read zeros in their place.
inline bool runs_family(const ClothModel& m, const SpringFamily& f) {
  return f.stiffness != 0.0 || f.damping != 0.0 || !m.skip_inactive_terms;
}
inline bool has_bending(const ClothModel& m) { return m.bending[0].stiffness > 0.0 || m.bending[1].stiffness > 0.0; }
inline int family_lo(const SpringFamily& f) { return std::max(0, -f.di); }
inline int family_hi(const SpringFamily& f, int nx) { return nx - std::max(0, f.di); }

// A whole lumped cloth's elements along its boundary lines weigh 1/2 (LatticeWeights): those
// along u (dj = 0) on rows 0 and ny - 1, those along v (di = 0) on columns 0 and nx - 1. Applied
// to the element row [lo, hi) just computed. Halving is exact, so these are bit for bit the
// forces of a cut cloth's elements of weight 1/2.
inline void halve_boundary(int di, int dj, int nx, int ny, int j, int lo, int hi, double* const* out) {
  for (int c = 0; c < 3; ++c) {
    if (dj == 0 && (j == 0 || j == ny - 1)) {
      for (int i = lo; i < hi; ++i) out[c][i] *= 0.5;
    } else if (di == 0) {
      if (lo == 0) out[c][0] *= 0.5;
      if (hi == nx) out[c][nx - 1] *= 0.5;
    }
  }
}

// Computes the elements owned by row j that reach row `first_needed` or above; a cut cloth's
// (kCut) weighted by its LatticeWeights, a whole lumped cloth's boundary halved.
template <bool kCut>
void row_elements_of(const ClothModel& m, const RowSource& x, const RowSource& v, int j, int first_needed,
                     KernelScratch& s) {
  const int slot = j % kRingDepth;
  const long row = static_cast<long>(j) * m.nx;
  for (int f = 0; f < kSpringFamilies; ++f) {
    const SpringFamily& fam = m.springs[f];
    if (j + fam.dj >= m.ny || j + fam.dj < first_needed || !runs_family(m, fam)) continue;
    const int lo = family_lo(fam), hi = family_hi(fam, m.nx);
    double* const out[3] = {s.spring(slot, f, 0), s.spring(slot, f, 1), s.spring(slot, f, 2)};
    const double* weight = kCut ? m.weights->spring[f].data() + row : nullptr;
    const bool damped = fam.damping > 0.0 || !m.skip_inactive_terms;
    damped ? family_row<true, kCut>(fam, x, v, j, lo, hi, weight, out[0], out[1], out[2])
           : family_row<false, kCut>(fam, x, v, j, lo, hi, weight, out[0], out[1], out[2]);
    if (!kCut && m.lumped) halve_boundary(fam.di, fam.dj, m.nx, m.ny, j, lo, hi, out);
  }
  if (runs_aero(m) && j + 1 < m.ny && j + 1 >= first_needed) {
    aero_row<kCut>(m.forces.wind.velocity, aero_coefficient(m), x, v, m.nx, j,
                   kCut ? m.cut->cell.data() + row : nullptr, s, slot);
  }
  if (!has_bending(m)) return;
  for (int b = 0; b < kBendingFamilies; ++b) {
    const BendingFamily& fam = m.bending[b];
    const int last_row = j + 2 * fam.dj;
    const int hi = m.nx - 2 * fam.di;
    if (last_row >= m.ny || last_row < first_needed || hi <= 0) continue;
    const double* weight = kCut ? m.weights->bending[b].data() + row : nullptr;
    if (fam.damping > 0.0) {
      bending_row<true, kCut>(fam, x, v, j, hi, weight, s, slot, b);
    } else {
      bending_row<false, kCut>(fam, x, v, j, hi, weight, s, slot, b);
    }
    if (!kCut && m.lumped) {
      double* const out[3] = {s.bending(slot, b, 0), s.bending(slot, b, 1), s.bending(slot, b, 2)};
      halve_boundary(fam.di, fam.dj, m.nx, m.ny, j, 0, hi, out);
    }
  }
}

inline void row_elements(const ClothModel& m, const RowSource& x, const RowSource& v, int j, int first_needed,
                         KernelScratch& s) {
  m.cut ? row_elements_of<true>(m, x, v, j, first_needed, s) : row_elements_of<false>(m, x, v, j, first_needed, s);
}

// How a lattice weighs its particles (LatticeWeights): all whole (tiles); a whole lumped cloth,
// whose shares are 1/2 on the boundary rows and columns and 1/4 at the corners; or a cut
// cloth, with a share per particle, and absent particles.
enum class LatticeKind { tiles, lumped, cut };

// a = F / m_p + g for row j, F the sum of the six spring families (out of row j: +f, into row
// j from row j - dj: -f), the bending triples that hold particle (i, j) as p0, p1 or p2
// (-g + 2 g - g, BendingFamily), the aerodynamic triangles of quad rows j and j-1, viscous
// wind c_w (u - v) and global damping -c_d v. With shares (m_p = share m, kKind lumped or cut),
// the elements' sum is divided by the share and the drag terms are not, so that they damp every
// particle at the same rate: a = (F / share + c_w (u - v) - c_d v) / m + g. Writes out[c][i]
// (by default s.accel()). A cut cloth's absent particles (weight 0) have no acceleration: they
// never move.
template <bool kAero, bool kViscous, bool kBending, LatticeKind kKind>
void finish_row_impl(const ClothModel& m, const RowSource& v, int j, KernelScratch& s, double* const* out_rows) {
  constexpr bool kCut = kKind == LatticeKind::cut;
  const int nx = m.nx;
  const int slot = j % kRingDepth;
  const double inv_mass = 1.0 / m.mass;
  const double cd = m.forces.damping;
  const double cw = kViscous ? viscous_coefficient(m) : 0.0;
  const double* zeros = s.zeros();
  const double* __restrict present = kCut ? m.cut->particle.data() + static_cast<long>(j) * nx : nullptr;
  const double* __restrict inverse_share = kCut ? m.weights->inverse_share.data() + static_cast<long>(j) * nx : nullptr;
  for (int c = 0; c < 3; ++c) {
    const double* out[kSpringFamilies];
    const double* in[kSpringFamilies];
    for (int f = 0; f < kSpringFamilies; ++f) {
      const SpringFamily& fam = m.springs[f];
      const bool runs = runs_family(m, fam);
      out[f] = runs && j + fam.dj < m.ny ? s.spring(slot, f, c) : zeros;
      in[f] = (runs && j - fam.dj >= 0 ? s.spring((j - fam.dj) % kRingDepth, f, c) : zeros) - fam.di;
    }
    // Bending along u: the triples of row j starting at i (p0), i - 1 (p1), i - 2 (p2) (the
    // row's entries past nx - 3 and the padding before it are zeros). Along v: those starting
    // at rows j, j - 1, j - 2, if they exist.
    const auto bending_row_of = [&](int b, int owner) {
      const bool exists = kBending && m.bending[b].stiffness > 0.0 && owner >= 0 && owner + 2 * m.bending[b].dj < m.ny &&
                          m.nx - 2 * m.bending[b].di > 0;
      return exists ? s.bending(owner % kRingDepth, b, c) : zeros;
    };
    const double* bu = bending_row_of(0, j);
    const double* bv0 = bending_row_of(1, j);
    const double* bv1 = bending_row_of(1, j - 1);
    const double* bv2 = bending_row_of(1, j - 2);
    const double* aa = kAero && j + 1 < m.ny ? s.aero(slot, 0, c) : zeros;  // quad row j
    const double* ab = kAero && j + 1 < m.ny ? s.aero(slot, 1, c) : zeros;
    const double* pa = kAero && j >= 1 ? s.aero((j - 1) % kRingDepth, 0, c) : zeros;  // quad row j-1
    const double* pb = kAero && j >= 1 ? s.aero((j - 1) % kRingDepth, 1, c) : zeros;
    const double g = m.forces.gravity[c];
    const double u = kViscous ? m.forces.wind.velocity[c] : 0.0;
    const double* __restrict vr = v.row(c, j);
    double* __restrict a = out_rows[c];
    // Particle i's elements' force, N.
    const auto element_sum = [&](int i) {
      // Summed as a tree (short dependency chains): by family type, then out minus in.
      double f = ((out[0][i] + out[1][i]) + (out[2][i] + out[3][i]) + (out[4][i] + out[5][i])) -
                 ((in[0][i] + in[1][i]) + (in[2][i] + in[3][i]) + (in[4][i] + in[5][i]));
      if constexpr (kBending) {
        f += (2.0 * bu[i - 1] - (bu[i] + bu[i - 2])) + (2.0 * bv1[i] - (bv0[i] + bv2[i]));
      }
      if constexpr (kAero) {
        // p00 of quad i (A, B), p10 of quad i-1 (A); p11 of quad i-1 below (A, B), p01 of quad i below (B).
        f += (aa[i] + ab[i] + aa[i - 1]) + (pa[i - 1] + pb[i - 1] + pb[i]);
      }
      return f;
    };
    // Particle i's acceleration from f, its elements' force over its share.
    const auto accelerate = [&](int i, double f) {
      if constexpr (kViscous) f += cw * (u - vr[i]);
      if constexpr (kCut) {
        a[i] = ((f - cd * vr[i]) * inv_mass + g) * present[i];
      } else {
        a[i] = (f - cd * vr[i]) * inv_mass + g;
      }
    };
    // The output row is never one of the input rows: no dependence between iterations.
    if constexpr (kKind == LatticeKind::tiles) {
#pragma GCC ivdep
      for (int i = 0; i < nx; ++i) accelerate(i, element_sum(i));
    } else if constexpr (kKind == LatticeKind::cut) {
#pragma GCC ivdep
      for (int i = 0; i < nx; ++i) accelerate(i, element_sum(i) * inverse_share[i]);
    } else {
      // Lumped: 1 / share by the row's pattern (KernelScratch::lumped_row), an L1-resident row
      // rather than a per-particle array.
      const double* __restrict pattern = s.lumped_row(j == 0 || j == m.ny - 1);
#pragma GCC ivdep
      for (int i = 0; i < nx; ++i) accelerate(i, element_sum(i) * pattern[i]);
    }
  }
}

template <bool kBending, LatticeKind kKind>
void finish_row_with(const ClothModel& m, const RowSource& v, int j, KernelScratch& s, double* const* out_rows) {
  const bool aero = runs_aero(m);
  const bool viscous = runs_viscous_wind(m);
  if (aero) {
    viscous ? finish_row_impl<true, true, kBending, kKind>(m, v, j, s, out_rows)
            : finish_row_impl<true, false, kBending, kKind>(m, v, j, s, out_rows);
  } else {
    viscous ? finish_row_impl<false, true, kBending, kKind>(m, v, j, s, out_rows)
            : finish_row_impl<false, false, kBending, kKind>(m, v, j, s, out_rows);
  }
}

template <bool kBending>
void finish_row_of(const ClothModel& m, const RowSource& v, int j, KernelScratch& s, double* const* out_rows) {
  if (m.cut) {
    finish_row_with<kBending, LatticeKind::cut>(m, v, j, s, out_rows);
  } else if (m.lumped) {
    finish_row_with<kBending, LatticeKind::lumped>(m, v, j, s, out_rows);
  } else {
    finish_row_with<kBending, LatticeKind::tiles>(m, v, j, s, out_rows);
  }
}

inline void finish_row(const ClothModel& m, const RowSource& v, int j, KernelScratch& s, double* const* out_rows) {
  has_bending(m) ? finish_row_of<true>(m, v, j, s, out_rows) : finish_row_of<false>(m, v, j, s, out_rows);
}

// Calls sink(j, a) for each row j in [row_begin, row_end), in order, where a[c][i] is the
// acceleration component c (m/s^2) of particle (i, j) at state (x, v).
template <class Sink>
void for_each_acceleration_row(const ClothModel& m, const RowSource& x, const RowSource& v, int row_begin, int row_end,
                               KernelScratch& s, Sink&& sink) {
  for (int j = std::max(0, row_begin - 2); j < row_begin; ++j) row_elements(m, x, v, j, row_begin, s);
  double* const rows[3] = {s.accel(0), s.accel(1), s.accel(2)};
  const double* a[3] = {rows[0], rows[1], rows[2]};
  for (int j = row_begin; j < row_end; ++j) {
    row_elements(m, x, v, j, j, s);
    finish_row(m, v, j, s, rows);
    sink(j, a);
  }
}

}  // namespace drape::detail
