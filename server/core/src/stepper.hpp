#pragma once
// One time step of one cloth, for each integration method.

#include <array>
#include <utility>
#include <vector>

#include "drape/core/simulation.hpp"
#include "lattice_kernel.hpp"
#include "lattice_system.hpp"

namespace drape::detail {

// The free particles (in each row, the runs [i0, i1) between pinned particles) and the pinned
// ones, row by row. The integrator updates only the free runs; with skip_pinned false it updates
// whole rows, and the pinned particles' results are then overwritten by their prescribed motion
// (the same state, at more cost: only to measure what the skip saves).
class FreeSpans {
 public:
  // Free: present (cut: LatticeCut::particle; null: every particle) and not pinned; pins sorted
  // by particle.
  void build(int nx, int ny, const LatticeCut* cut, const std::vector<Pin>& pins, bool skip_pinned);
  // f(i0, i1) for each run of free particles of row j.
  template <class F>
  void for_row(int j, F&& f) const {
    for (int k = m_row_begin[j]; k < m_row_begin[j + 1]; ++k) f(m_spans[k].first, m_spans[k].second);
  }
  // f(i0, i1) for each run of row j that the integrator updates.
  template <class F>
  void for_updated_row(int j, F&& f) const {
    if (m_skip_pinned) {
      for_row(j, f);
    } else {
      f(0, m_nx);
    }
  }
  // Indices into the pin list of the pins in row j.
  int pins_begin(int j) const { return m_pin_begin[j]; }
  int pins_end(int j) const { return m_pin_begin[j + 1]; }
  long free_count() const { return m_free; }

 private:
  std::vector<int> m_row_begin;              // (ny + 1) offsets into m_spans
  std::vector<std::pair<int, int>> m_spans;  // [i0, i1) within the row
  std::vector<int> m_pin_begin;              // (ny + 1) offsets into the pin list
  long m_free = 0;
  int m_nx = 0;
  bool m_skip_pinned = true;
};

// Rows [begin, end) of band t when ny rows are split into `count` bands.
inline std::pair<int, int> band_rows(int t, int count, int ny) {
  return {static_cast<int>(static_cast<long>(ny) * t / count),
          static_cast<int>(static_cast<long>(ny) * (t + 1) / count)};
}

// Row rings of one band of the pipelined RK4 (see step_rk4 in stepper.cpp).
class Rk4Band {
 public:
  static constexpr int kRows = 8;  // ring depth: a power of two above the 7 rows alive at once
  enum Ring { kX2, kV2, kX3, kV3, kX4, kV4, kA1, kA2, kA3, kRingCount };
  void resize(int nx) {
    m_nx = nx;
    m_stride = padded_stride(nx);
    m_storage.assign(static_cast<std::size_t>(kRingCount) * 3 * kRows * m_stride);
    for (KernelScratch& s : stages) s.resize(nx);
  }
  int nx() const { return m_nx; }
  double* row(Ring ring, int c, int j) { return base(ring, c) + static_cast<long>(j & (kRows - 1)) * m_stride; }
  RowSource source(Ring ring) { return {{base(ring, 0), base(ring, 1), base(ring, 2)}, m_stride, kRows - 1}; }
  std::array<KernelScratch, 4> stages;  // one element ring per RK stage

 private:
  double* base(Ring ring, int c) {
    return m_storage.data() + static_cast<std::size_t>(ring * 3 + c) * kRows * m_stride;
  }
  int m_nx = 0;
  int m_stride = 0;  // doubles per ring row: whole cache lines
  AlignedBuffer m_storage;
};

// Buffers of the implicit methods' steps (implicit.hpp).
struct ImplicitBuffers {
  Field3 x_hat, w_hat;      // the stage equation's constants (n x 3)
  Field3 w, w_last, delta;  // the iterate, the last one and Newton's update (n x 3, m/s)
  Field3 xs, vs;            // the stage state the forces are evaluated at (n x 3)
  Field3 a;                 // its accelerations (n x 3, m/s^2)
  Field3 start_x, start_v;  // the state before a step that may be retried in parts (n x 3)
  Eigen::VectorXd rhs;      // (3 present particles, LatticeSystem::unknown): -M r, then Newton's update
  std::vector<char> fixed;  // (n) pinned or absent: not an unknown
  // Particles held on an obstacle's contact plane n . x' = offset (implicit.hpp), each with the
  // velocity along n that puts it there, and n . r of its residual before r is projected onto
  // the plane (beta n . r is the obstacle's push, m; negative: a pull).
  struct Hold {
    int particle;
    Vec3 normal;
    double offset;  // m
    double speed;   // m/s
    double push;    // m/s
  };
  std::vector<Hold> holds;
  std::vector<int> hold_of;  // (n) index into holds, -1 if not held
  LatticeSystem system;
};

// Buffers of one cloth's steps, allocated once (and again only when the cloth is rebuilt).
struct Workspace {
  Field3 x_out, v_out;  // the state after the step (n x 3)
  Field3 xs;            // dopri5: stage positions (n x 3)
  Field3 v_pred;        // velocity Verlet: the predicted end velocity (n x 3)
  Field3 accel;         // velocity Verlet: a at the start of the next step (n x 3)
  bool accel_valid = false;
  std::array<Field3, 7> stage_v;       // dopri5: stage velocities V_s = k_x,s (n x 3 each)
  std::array<Field3, 7> stage_a;       // dopri5: stage accelerations A_s = k_v,s (n x 3 each)
  bool fsal_valid = false;             // dopri5: stage_a[0] = a(x, v) of the current state
  std::vector<KernelScratch> scratch;  // one per band
  std::vector<Rk4Band> rk4;            // one per band, rk4 only
  ImplicitBuffers implicit;            // implicit methods only
  std::vector<double> row_sums;        // one per lattice row, for reductions in a fixed order
  std::vector<long> row_updates;       // particles the integrator updated in each row this step
  // Per row, the largest squared speed of its free particles (m^2/s^2) and whether all are
  // finite, for the health check after a step (see note_row_speeds). The fixed-step methods
  // note them as they write each row of the new velocities, so that a step without contacts
  // needs no pass of its own for the check.
  std::vector<double> row_speed2;
  std::vector<char> row_finite;
  bool row_speeds_valid = false;  // set by the step that noted them, cleared by their reader

  // Sizes every buffer for the lattice (and its cut, null: none), band count and method. Buffers
  // that keep their size keep their contents, so the cached accelerations survive a change of
  // band count.
  void allocate(int nx, int ny, const LatticeCut* cut, int bands, Method method);
  void invalidate() { accel_valid = fsal_valid = false; }
};

// |v|^2 = (v_x^2 + v_y^2) + v_z^2 of numbers or, element by element, of Eigen arrays: one
// definition, so that every speed check gets the same bits.
template <class T>
auto squared_speed(const T& x, const T& y, const T& z) {
  return (x * x + y * y) + z * z;
}

// Notes in ws.row_speed2[j] and ws.row_finite[j] the largest squared speed of row j's free
// particles in the field v (n x 3) and whether every one is finite.
void note_row_speeds(const FreeSpans& spans, int nx, const MutableFieldView& v, int j, Workspace& ws);

struct StepContext {
  const ClothModel& model;
  const std::vector<Pin>& pins;
  const FreeSpans& spans;
  Executor* executor;
  int bands;
  WorkCounters& counters;
  const Clock* clock;  // times the implicit methods' linear algebra (null: none)
};

// a(x, v) of every particle into a (n x 3, m/s^2), over the context's bands.
void evaluate_accelerations(const StepContext& ctx, Workspace& ws, const Field3& x, const Field3& v, Field3& a);

// Puts each pinned particle where its prescribed motion has it tau seconds into the step.
void place_pins(const StepContext& ctx, Field3& x, Field3& v, double tau);

// Ends a step whose new state is in ws.x_out / ws.v_out: pins at tau seconds into their motion,
// a cut cloth's absent particles kept, the buffers swapped (the old state then in ws.x_out /
// ws.v_out) and the work counted.
void finish_step(const StepContext& ctx, Workspace& ws, Field3& x, Field3& v, double tau);

// Advances (x, v) by h with a fixed-step method. Afterwards the previous state is in
// ws.x_out / ws.v_out (the buffers are swapped, not copied).
void step_fixed(Method method, const StepContext& ctx, Workspace& ws, Field3& x, Field3& v, double h);

// Tries one Dormand-Prince 5(4) step of size h with mixed error tolerance tol. When accepted it
// advances (x, v) as step_fixed does; h_next is the next step to try. A non-finite error
// estimate (a non-finite state) is reported as such, leaving (x, v) unchanged.
enum class TrialStep { accepted, rejected, non_finite };
TrialStep step_dopri5(const StepContext& ctx, Workspace& ws, Field3& x, Field3& v, double h, double tol,
                      double& h_next);

}  // namespace drape::detail
