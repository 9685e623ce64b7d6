#pragma once
// The linear system of an implicit step on a cloth lattice (implicit.hpp), and its solution.
//
// A (3n x 3n, n = nx ny particles, unknown 3p + c for component c of particle p) is symmetric,
// positive definite but where compressed springs make it indefinite (jacobian.hpp), and made of
// 3 x 3 blocks A_pq; its LDL^T factorisation needs no pivoting for either. Every force element of the lattice joins
// particles at most two spacings apart along a lattice line, or one apart diagonally, so block
// (p, q), q >= p in lattice order, is nonzero only for q - p among the seven offsets
//   (0, 0), (1, 0), (2, 0), (-1, 1), (0, 1), (1, 1), (0, 2)      (di, dj)
// (the spring families, the bending triples' ends and the wind triangles' corners). The
// pattern depends only on the lattice's shape: it is built and analysed (the fill-reducing
// ordering and the elimination tree of the sparse Cholesky factorisation) once per shape, and
// every step only refills the values and refactors them numerically.
//
// Only present particles (all but a cut cloth's absent ones) are unknowns, numbered in lattice
// order, so the kept part of a cut cloth has the very system of the whole cloth of that part.
// Pinned particles keep their rows and columns, which hold the block m I (m a particle's mass,
// for scale) and nothing else; with a zero right-hand side their solution is zero. A particle
// held on an obstacle (hold()) is an unknown only along its contact plane.

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <array>
#include <memory>
#include <vector>

#include "drape/core/types.hpp"

namespace drape::detail {

class LatticeSystem {
 public:
  static constexpr int kOffsets = 7;
  static constexpr std::array<std::array<int, 2>, kOffsets> kOffset{
      {{0, 0}, {1, 0}, {2, 0}, {-1, 1}, {0, 1}, {1, 1}, {0, 2}}};

  // Builds the pattern for an nx x ny lattice of the given present particles (n; empty: all)
  // and analyses it, unless it already has that shape.
  void shape(int nx, int ny, const std::vector<double>& present);
  // Zeros every value and marks which particles are fixed (n): pinned or absent.
  void begin(const std::vector<char>& fixed, double fixed_scale);
  // Holds particle p (not fixed) along the unit normal n, after begin() and before any add():
  // the system becomes S A S + m n n^T with S = I - n n^T at p (I elsewhere; m = fixed_scale),
  // Baraff and Witkin's filter for a particle held on an obstacle's surface. Solved with a
  // right-hand side without a component along n at p, its solution has none either, and
  // elsewhere it is the solution of A restricted to the motions that keep p on its plane.
  void hold(int p, const Vec3& n);
  // Adds b to block (p, q) and, by symmetry, b^T to block (q, p); p == q adds b (symmetric) to
  // the diagonal block. Blocks that touch a fixed particle are left out.
  void add(int p, int q, const Mat3& b);
  // b on the diagonal blocks of p and q and -b on (p, q): the Hessian block pattern of an energy
  // of x_q - x_p (a spring, with b its 3 x 3 stiffness).
  void add_pair(int p, int q, const Mat3& b) {
    add(p, p, b);
    add(q, q, b);
    add(p, q, -b);
  }
  // Factors the values (numerically; the analysis is the shape's). False if a pivot vanishes.
  bool factor();
  // Readies the values for conjugate gradients instead: the Jacobi preconditioner, 1 / A_ii.
  void precondition();
  // Solves A y = b by Jacobi-preconditioned conjugate gradients from y = 0 (A must be positive
  // definite), in place, until |A y - b| <= tolerance |b| or 9 unknowns() iterations (three
  // times A's size, the bound of exact arithmetic, for round-off); returns the iterations taken.
  int solve_iteratively(Eigen::VectorXd& b, double tolerance);
  // Whether the last factorisation has a negative pivot: A is then indefinite.
  bool indefinite() const { return m_ldlt->vectorD().minCoeff() < 0.0; }
  // Solves A y = b (3 unknowns(), entry 3 unknown(p) + c) with the last factorisation, in place.
  void solve(Eigen::VectorXd& b) const;
  int unknowns() const { return m_unknowns; }        // present particles
  int unknown(int p) const { return m_unknown[p]; }  // particle p's number among them, -1 if absent

  int nx() const { return m_nx; }
  int ny() const { return m_ny; }
  const Eigen::SparseMatrix<double>& lower() const { return m_a; }  // A's lower triangle

 private:
  // Index into the matrix's values of entry (3 u(q) + b, 3 u(p) + a) of block (p, q), q >= p,
  // u = unknown(): base + b (for p == q, entries b >= a only, at base + b - a).
  int& base(int p, int k, int a) { return m_base[(static_cast<std::size_t>(p) * kOffsets + k) * 3 + a]; }
  int offset_index(int p, int q) const;

  int m_nx = 0;
  int m_ny = 0;
  std::vector<double> m_present;  // (n) as given to shape()
  std::vector<int> m_unknown;     // (n)
  int m_unknowns = 0;
  Eigen::SparseMatrix<double> m_a;  // lower triangle of A, column-major
  std::vector<int> m_base;          // (n x kOffsets x 3), -1 where the block is not in the lattice
  std::vector<char> m_fixed;        // (n)
  std::vector<Vec3> m_normal;       // (n) the normal a particle is held along, zero if it is not
  bool m_any_held = false;
  double m_fixed_scale = 1.0;
  using Cholesky = Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::AMDOrdering<int>>;
  std::unique_ptr<Cholesky> m_ldlt;  // analysed for the pattern (not copyable: held by pointer)
  using Iterative =
      Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::DiagonalPreconditioner<double>>;
  std::unique_ptr<Iterative> m_cg;
};

}  // namespace drape::detail
