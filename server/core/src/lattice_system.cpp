#include "lattice_system.hpp"

#include <algorithm>
#include <cassert>

namespace drape::detail {

void LatticeSystem::shape(int nx, int ny, const std::vector<double>& present) {
  if (nx == m_nx && ny == m_ny && present == m_present && m_ldlt) return;
  m_nx = nx;
  m_ny = ny;
  m_present = present;
  const int n = nx * ny;
  m_unknown.assign(n, -1);
  m_unknowns = 0;
  for (int p = 0; p < n; ++p) {
    if (present.empty() || present[p] != 0.0) m_unknown[p] = m_unknowns++;
  }
  // Calls f(p, k, q) for each block (p, q = p + offset k) between present particles.
  const auto for_each_block = [&](auto&& f) {
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const int p = j * nx + i;
        if (m_unknown[p] < 0) continue;
        for (int k = 0; k < kOffsets; ++k) {
          const auto [di, dj] = kOffset[k];
          if (i + di < 0 || i + di >= nx || j + dj >= ny) continue;
          const int q = (j + dj) * nx + i + di;
          if (m_unknown[q] >= 0) f(p, k, q);
        }
      }
    }
  };
  // Entries of the lower triangle, block by block: of block (p, q), column 3 u(p) + a holds rows
  // 3 u(q) + b (b >= a when p == q).
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(static_cast<std::size_t>(m_unknowns) * kOffsets * 9);
  for_each_block([&](int p, int, int q) {
    for (int a = 0; a < 3; ++a) {
      for (int b = q == p ? a : 0; b < 3; ++b) entries.emplace_back(3 * m_unknown[q] + b, 3 * m_unknown[p] + a, 0.0);
    }
  });
  m_a.resize(3 * m_unknowns, 3 * m_unknowns);
  m_a.setFromTriplets(entries.begin(), entries.end());
  m_a.makeCompressed();
  // Where each block's columns start in the values: rows are sorted within a column, so the
  // entry (3 u(q), 3 u(p) + a) (or (3 u(p) + a, 3 u(p) + a) on the diagonal) is found by a search.
  m_base.assign(static_cast<std::size_t>(n) * kOffsets * 3, -1);
  const int* outer = m_a.outerIndexPtr();
  const int* inner = m_a.innerIndexPtr();
  for_each_block([&](int p, int k, int q) {
    for (int a = 0; a < 3; ++a) {
      const int column = 3 * m_unknown[p] + a;
      const int row = q == p ? column : 3 * m_unknown[q];
      const int* at = std::lower_bound(inner + outer[column], inner + outer[column + 1], row);
      assert(at != inner + outer[column + 1] && *at == row);
      base(p, k, a) = static_cast<int>(at - inner);
    }
  });
  m_ldlt = std::make_unique<Cholesky>();
  m_ldlt->analyzePattern(m_a);
}

void LatticeSystem::begin(const std::vector<char>& fixed, double fixed_scale) {
  assert(static_cast<int>(fixed.size()) == m_nx * m_ny);
  std::fill(m_a.valuePtr(), m_a.valuePtr() + m_a.nonZeros(), 0.0);
  m_fixed = fixed;
  m_fixed_scale = fixed_scale;
  if (m_any_held) std::fill(m_normal.begin(), m_normal.end(), Vec3::Zero());
  m_any_held = false;
  for (int p = 0; p < m_nx * m_ny; ++p) {
    if (!fixed[p] || m_unknown[p] < 0) continue;
    for (int a = 0; a < 3; ++a) m_a.valuePtr()[base(p, 0, a)] = fixed_scale;
  }
}

void LatticeSystem::hold(int p, const Vec3& n) {
  assert(!m_fixed[p] && m_unknown[p] >= 0);
  m_normal.resize(m_fixed.size(), Vec3::Zero());
  m_normal[p] = n;
  m_any_held = true;
  double* values = m_a.valuePtr();
  for (int a = 0; a < 3; ++a) {
    for (int r = a; r < 3; ++r) values[base(p, 0, a) + r - a] += m_fixed_scale * n[r] * n[a];
  }
}

int LatticeSystem::offset_index(int p, int q) const {
  const int di = q % m_nx - p % m_nx;
  const int dj = q / m_nx - p / m_nx;
  for (int k = 0; k < kOffsets; ++k) {
    if (kOffset[k][0] == di && kOffset[k][1] == dj) return k;
  }
  assert(false && "no force element joins these particles");
  return 0;
}

void LatticeSystem::add(int p, int q, const Mat3& b_in) {
  if (m_fixed[p] || m_fixed[q]) return;
  Mat3 filtered;
  if (m_any_held) {  // S_p b S_q (hold())
    filtered = b_in;
    const Vec3 &np = m_normal[p], &nq = m_normal[q];
    filtered -= np * (np.transpose() * filtered);
    filtered -= (filtered * nq) * nq.transpose();
  }
  const Mat3& b = m_any_held ? filtered : b_in;
  double* values = m_a.valuePtr();
  if (p == q) {
    for (int a = 0; a < 3; ++a) {
      const int at = base(p, 0, a);
      for (int r = a; r < 3; ++r) values[at + r - a] += b(r, a);
    }
    return;
  }
  // The lower triangle stores block (later, earlier): for q after p that is A_qp = b^T, entry
  // (3 q + r, 3 p + a) = b(a, r); otherwise A_pq = b itself.
  const bool ordered = q > p;
  const int col = ordered ? p : q;
  const int row = ordered ? q : p;
  const int k = offset_index(col, row);
  for (int a = 0; a < 3; ++a) {
    const int at = base(col, k, a);
    for (int r = 0; r < 3; ++r) values[at + r] += ordered ? b(a, r) : b(r, a);
  }
}

bool LatticeSystem::factor() {
  m_ldlt->factorize(m_a);
  return m_ldlt->info() == Eigen::Success;
}

void LatticeSystem::solve(Eigen::VectorXd& b) const { b = m_ldlt->solve(b); }

void LatticeSystem::precondition() {
  if (!m_cg) m_cg = std::make_unique<Iterative>();
  m_cg->compute(m_a);
}

int LatticeSystem::solve_iteratively(Eigen::VectorXd& b, double tolerance) {
  m_cg->setTolerance(tolerance);
  m_cg->setMaxIterations(3 * m_a.rows());
  b = m_cg->solve(b).eval();
  return static_cast<int>(m_cg->iterations());
}

}  // namespace drape::detail
