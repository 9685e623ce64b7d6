#include "stepper.hpp"

#include <algorithm>
#include <cmath>

namespace drape::detail {

void FreeSpans::build(int nx, int ny, const LatticeCut* cut, const std::vector<Pin>& pins, bool skip_pinned) {
  m_nx = nx;
  m_skip_pinned = skip_pinned;
  m_row_begin.assign(ny + 1, 0);
  m_pin_begin.assign(ny + 1, 0);
  m_spans.clear();
  m_free = 0;
  // The runs of row j between pins (and, cut, absent particles).
  const auto add_runs = [&](int j, int i0, int i1) {
    if (!cut) {
      if (i1 > i0) m_spans.emplace_back(i0, i1);
      return;
    }
    const double* present = cut->particle.data() + static_cast<long>(j) * nx;
    for (int i = i0; i < i1;) {
      for (; i < i1 && present[i] == 0.0; ++i) {
      }
      const int start = i;
      for (; i < i1 && present[i] != 0.0; ++i) {
      }
      if (i > start) m_spans.emplace_back(start, i);
    }
  };
  int k = 0;
  for (int j = 0; j < ny; ++j) {
    m_row_begin[j] = static_cast<int>(m_spans.size());
    m_pin_begin[j] = k;
    int start = 0;
    for (; k < static_cast<int>(pins.size()) && pins[k].particle < (j + 1) * nx; ++k) {
      const int i = pins[k].particle - j * nx;
      add_runs(j, start, i);
      start = i + 1;
    }
    add_runs(j, start, nx);
  }
  m_row_begin[ny] = static_cast<int>(m_spans.size());
  m_pin_begin[ny] = k;
  for (const auto& [i0, i1] : m_spans) m_free += i1 - i0;
}

void Workspace::allocate(int nx, int ny, const LatticeCut* cut, int bands, Method method) {
  const Eigen::Index n = static_cast<Eigen::Index>(nx) * ny;
  // Sizes a buffer for n particles if the method uses it, frees it otherwise.
  const auto need = [n](Field3& f, bool used) {
    const Eigen::Index rows = used ? n : 0;
    if (f.rows() != rows) f.setZero(rows, 3);
  };
  const bool verlet = method == Method::velocity_verlet;
  const bool dopri5 = method == Method::dopri5;
  need(x_out, true);
  need(v_out, true);
  need(xs, dopri5);
  need(v_pred, verlet);
  need(accel, verlet);
  for (int s = 0; s < 7; ++s) {
    need(stage_v[s], dopri5);
    need(stage_a[s], dopri5);
  }
  // Row buffers are rebuilt only when their shape changes (they hold nothing between steps).
  if (static_cast<int>(scratch.size()) != bands || scratch.front().nx() != nx) {
    scratch.clear();
    scratch.resize(bands);
    for (KernelScratch& s : scratch) s.resize(nx);
  }
  const int rk4_bands = method == Method::rk4 ? bands : 0;
  if (static_cast<int>(rk4.size()) != rk4_bands || (rk4_bands > 0 && rk4.front().nx() != nx)) {
    rk4.clear();
    rk4.resize(rk4_bands);
    for (Rk4Band& b : rk4) b.resize(nx);
  }
  const bool implicit_method = is_implicit(method);
  for (Field3* f : {&implicit.x_hat, &implicit.w_hat, &implicit.w, &implicit.w_last, &implicit.delta, &implicit.xs,
                    &implicit.vs, &implicit.a, &implicit.start_x, &implicit.start_v}) {
    need(*f, implicit_method);
  }
  if (implicit_method) {
    implicit.system.shape(nx, ny, cut ? cut->particle : std::vector<double>{});  // analysed once per shape
    implicit.rhs.setZero(3 * implicit.system.unknowns());
  } else {
    implicit.rhs.resize(0);
    implicit.system = LatticeSystem{};
  }
  row_sums.assign(ny, 0.0);
  row_updates.assign(ny, 0);
  row_speed2.assign(ny, 0.0);
  row_finite.assign(ny, 1);
  row_speeds_valid = false;
  if (!verlet) accel_valid = false;
  if (!dopri5) fsal_valid = false;
}

void note_row_speeds(const FreeSpans& spans, int nx, const MutableFieldView& v, int j, Workspace& ws) {
  using Row = Eigen::Map<const Eigen::ArrayXd>;
  const long o = static_cast<long>(j) * nx;
  double top = 0.0;
  bool finite = true;
  spans.for_row(j, [&](int i0, int i1) {
    const Row vx(v.c[0] + o + i0, i1 - i0), vy(v.c[1] + o + i0, i1 - i0), vz(v.c[2] + o + i0, i1 - i0);
    const auto speed2 = squared_speed(vx, vy, vz);
    top = std::max(top, speed2.maxCoeff());
    finite = finite && speed2.allFinite();
  });
  ws.row_speed2[j] = top;
  ws.row_finite[j] = finite;
}

namespace {

// The sink of an evaluation that keeps its accelerations: row j of each component into a
// (n x 3).
auto row_store(Field3& a, int nx) {
  return [out = mutable_view(a), nx](int j, const double* const* row) {
    for (int c = 0; c < 3; ++c) std::copy(row[c], row[c] + nx, out.c[c] + static_cast<long>(j) * nx);
  };
}

// Runs the force kernel on the state (x, v) over every band; sink(j, a) receives each row's
// accelerations a[c][i], i in [0, nx).
template <class Sink>
void evaluate(const StepContext& ctx, Workspace& ws, const Field3& x, const Field3& v, Sink& sink) {
  const RowSource xs = rows_of(x, ctx.model.nx);
  const RowSource vs = rows_of(v, ctx.model.nx);
  auto task = [&](int t) {
    const auto [r0, r1] = band_rows(t, ctx.bands, ctx.model.ny);
    for_each_acceleration_row(ctx.model, xs, vs, r0, r1, ws.scratch[t], sink);
  };
  parallel_for(ctx.executor, ctx.bands, task);
  ++ctx.counters.force_evaluations;
  if (runs_wind(ctx.model)) ++ctx.counters.wind_evaluations;
}

// Calls f(begin, end) for each run of particles the integrator updates (global indices), split
// over the bands.
template <class F>
void for_updated_runs(const StepContext& ctx, F&& f) {
  auto task = [&](int t) {
    const auto [r0, r1] = band_rows(t, ctx.bands, ctx.model.ny);
    for (int j = r0; j < r1; ++j) {
      ctx.spans.for_updated_row(j, [&](int i0, int i1) { f(j * ctx.model.nx + i0, j * ctx.model.nx + i1); });
    }
  };
  parallel_for(ctx.executor, ctx.bands, task);
}


// Classic RK4 on x' = v, v' = a(x, v), stage by stage:
//   k1 = (v0, a1 = a(x0, v0)),           X2 = x0 + h/2 v0, V2 = v0 + h/2 a1
//   k2 = (V2, a2 = a(X2, V2)),           X3 = x0 + h/2 V2, V3 = v0 + h/2 a2
//   k3 = (V3, a3 = a(X3, V3)),           X4 = x0 + h V3,   V4 = v0 + h a3
//   k4 = (V4, a4 = a(X4, V4)),
//   x' = x0 + h/6 (v0 + 2 V2 + 2 V3 + V4) = x0 + h v0 + h^2/6 (a1 + a2 + a3)
//   v' = v0 + h/6 (a1 + 2 a2 + 2 a3 + a4).
//
// The stages are pipelined over lattice rows: stage s finishes row q as soon as stage s-1 has
// finished rows up to q + 2 (all that the elements of row q reach), so each stage's state and
// a1 .. a3 live in rings of 8 rows that stay in cache, and only x0, v0 and the result touch
// whole fields.
// A band of rows [r0, r1) runs stage s over [r0 - 2 (4 - s), r1 + 2 (4 - s)), recomputing the
// rows its neighbours own, so bands need no synchronisation and every row's arithmetic is the
// same whatever the banding.
void rk4_band(const StepContext& ctx, Rk4Band& band, Workspace& ws, const Field3& x, const Field3& v, double h, int r0,
              int r1) {
  using R = Rk4Band;
  const ClothModel& m = ctx.model;
  const int nx = m.nx;
  const int ny = m.ny;
  const RowSource x0 = rows_of(x, nx);
  const RowSource v0 = rows_of(v, nx);
  const RowSource stage_x[5] = {x0, x0, band.source(R::kX2), band.source(R::kX3), band.source(R::kX4)};
  const RowSource stage_v[5] = {v0, v0, band.source(R::kV2), band.source(R::kV3), band.source(R::kV4)};
  const double stage_time[5] = {0.0, 0.0, h / 2.0, h / 2.0, h};  // of each stage's input
  int next[5];
  int end[5];
  for (int s = 1; s <= 4; ++s) {
    next[s] = std::max(0, r0 - 2 * (4 - s));
    end[s] = std::min(ny, r1 + 2 * (4 - s));
  }
  const MutableFieldView xo = mutable_view(ws.x_out);
  const MutableFieldView vo = mutable_view(ws.v_out);
  const double half = h / 2.0;
  const double x_weight = h * h / 6.0;
  const double v_weight = h / 6.0;

  // Stage s finishes row q: accelerations, then this stage's share of the update. The rows a
  // loop reads and writes are distinct ring rows, hence `ivdep`.
  const auto finish = [&](int s, int q) {
    KernelScratch& ks = band.stages[s - 1];
    if (q == std::max(0, r0 - 2 * (4 - s))) {
      for (int j = std::max(0, q - 2); j < q; ++j) row_elements(m, stage_x[s], stage_v[s], j, q, ks);
    }
    row_elements(m, stage_x[s], stage_v[s], q, q, ks);
    // Stages 1-3 write their accelerations straight into the rings the last stage reads.
    const R::Ring kept = s == 1 ? R::kA1 : s == 2 ? R::kA2 : R::kA3;
    double* const a_rows[3] = {s < 4 ? band.row(kept, 0, q) : ks.accel(0), s < 4 ? band.row(kept, 1, q) : ks.accel(1),
                               s < 4 ? band.row(kept, 2, q) : ks.accel(2)};
    finish_row(m, stage_v[s], q, ks, a_rows);
    for (int c = 0; c < 3; ++c) {
      const double* __restrict a = a_rows[c];
      const double* __restrict xr = x0.row(c, q);
      const double* __restrict vr = v0.row(c, q);
      const double* __restrict vs = stage_v[s].row(c, q);  // this stage's k_x
      switch (s) {
        case 1:
        case 2:
        case 3: {  // form the next stage's state
          const double next_step = s == 3 ? h : half;
          double* __restrict xn = band.row(s == 1 ? R::kX2 : s == 2 ? R::kX3 : R::kX4, c, q);
          double* __restrict vn = band.row(s == 1 ? R::kV2 : s == 2 ? R::kV3 : R::kV4, c, q);
#pragma GCC ivdep
          for (int i = 0; i < nx; ++i) {
            xn[i] = xr[i] + next_step * vs[i];
            vn[i] = vr[i] + next_step * a[i];
          }
          break;
        }
        case 4: {
          const double* __restrict a1 = band.row(R::kA1, c, q);
          const double* __restrict a2 = band.row(R::kA2, c, q);
          const double* __restrict a3 = band.row(R::kA3, c, q);
          double* __restrict xf = xo.c[c] + static_cast<long>(q) * nx;
          double* __restrict vf = vo.c[c] + static_cast<long>(q) * nx;
          ctx.spans.for_updated_row(q, [&](int i0, int i1) {
#pragma GCC ivdep
            for (int i = i0; i < i1; ++i) {
              xf[i] = xr[i] + h * vr[i] + x_weight * ((a1[i] + a2[i]) + a3[i]);
              vf[i] = vr[i] + v_weight * (((a1[i] + 2.0 * a2[i]) + 2.0 * a3[i]) + a[i]);
            }
            if (c == 0) ws.row_updates[q] += i1 - i0;
          });
          break;
        }
      }
    }
    if (s == 4) note_row_speeds(ctx.spans, nx, vo, q, ws);  // the row is still in cache
    if (s < 4) {  // the next stage sees pinned particles on their prescribed paths
      const R::Ring xn = s == 1 ? R::kX2 : s == 2 ? R::kX3 : R::kX4;
      const R::Ring vn = s == 1 ? R::kV2 : s == 2 ? R::kV3 : R::kV4;
      for (int k = ctx.spans.pins_begin(q); k < ctx.spans.pins_end(q); ++k) {
        const Pin& pin = ctx.pins[k];
        const int i = pin.particle - q * nx;
        for (int c = 0; c < 3; ++c) {
          band.row(xn, c, q)[i] = pin.position[c] + stage_time[s + 1] * pin.velocity[c];
          band.row(vn, c, q)[i] = pin.velocity[c];
        }
      }
    }
  };

  while (next[4] < end[4]) {
    for (int s = 1; s <= 4; ++s) {
      if (next[s] >= end[s]) continue;
      // Stage s's row q needs stage s-1's rows up to q + 2.
      if (s > 1 && next[s - 1] < std::min(next[s] + 3, end[s - 1])) continue;
      finish(s, next[s]++);
    }
  }
}

void step_rk4(const StepContext& ctx, Workspace& ws, Field3& x, Field3& v, double h) {
  auto task = [&](int t) {
    const auto [r0, r1] = band_rows(t, ctx.bands, ctx.model.ny);
    rk4_band(ctx, ws.rk4[t], ws, x, v, h, r0, r1);
  };
  parallel_for(ctx.executor, ctx.bands, task);
  ws.row_speeds_valid = true;
  ctx.counters.force_evaluations += 4;
  if (runs_wind(ctx.model)) ctx.counters.wind_evaluations += 4;
  finish_step(ctx, ws, x, v, h);
}

// Explicit Euler: x' = x + h v, v' = v + h a(x, v). Symplectic Euler: v' = v + h a(x, v), x' = x + h v'.
void step_euler(const StepContext& ctx, Workspace& ws, Field3& x, Field3& v, double h, bool symplectic) {
  const int nx = ctx.model.nx;
  const MutableFieldView xo = mutable_view(ws.x_out), vo = mutable_view(ws.v_out);
  const RowSource x0 = rows_of(x, nx), v0 = rows_of(v, nx);
  auto sink = [&](int j, const double* const* a) {
    ctx.spans.for_updated_row(j, [&](int i0, int i1) {
      for (int c = 0; c < 3; ++c) {
        const double* __restrict ar = a[c];
        const double* __restrict xr = x0.row(c, j);
        const double* __restrict vr = v0.row(c, j);
        double* __restrict xf = xo.c[c] + static_cast<long>(j) * nx;
        double* __restrict vf = vo.c[c] + static_cast<long>(j) * nx;
        for (int i = i0; i < i1; ++i) {
          vf[i] = vr[i] + h * ar[i];
          xf[i] = xr[i] + h * (symplectic ? vf[i] : vr[i]);
        }
      }
      ws.row_updates[j] += i1 - i0;
    });
    note_row_speeds(ctx.spans, nx, vo, j, ws);
  };
  evaluate(ctx, ws, x, v, sink);
  ws.row_speeds_valid = true;
  finish_step(ctx, ws, x, v, h);
}

// Velocity Verlet with velocity-dependent forces, kept second order by evaluating the new
// acceleration at a predicted end velocity. With a0 the acceleration carried from the last step,
//   v_half = v + h/2 a0,  x' = x + h v_half,  v_pred = v_half + h/2 a0 = v + h a0,
//   a' = a(x', v_pred),   v' = v_half + h/2 a'.
// v_pred is v(t + h) to O(h^2), so the damping and wind terms of a' err by O(h^2) and the step
// by O(h^3); without them v_pred plays no part and this is the textbook scheme. a' is carried
// to the next step: one force evaluation per step.
void step_verlet(const StepContext& ctx, Workspace& ws, Field3& x, Field3& v, double h) {
  const int nx = ctx.model.nx;
  const MutableFieldView acc = mutable_view(ws.accel);
  auto store = row_store(ws.accel, nx);
  if (!ws.accel_valid) evaluate(ctx, ws, x, v, store);
  // The drift keeps x' and v_pred only; the kick recovers v_half = v_pred - h/2 a0 from the
  // carried a0 before it overwrites it with a', so that no third field is written.
  const MutableFieldView xo = mutable_view(ws.x_out), vp = mutable_view(ws.v_pred);
  const RowSource x0 = rows_of(x, nx), v0 = rows_of(v, nx);
  for_updated_runs(ctx, [&](int begin, int end) {
    for (int c = 0; c < 3; ++c) {
      for (int i = begin; i < end; ++i) {
        const double half = v0.base[c][i] + 0.5 * h * acc.c[c][i];  // v_half
        xo.c[c][i] = x0.base[c][i] + h * half;
        vp.c[c][i] = half + 0.5 * h * acc.c[c][i];
      }
    }
  });
  place_pins(ctx, ws.x_out, ws.v_pred, h);
  const MutableFieldView vo = mutable_view(ws.v_out);
  auto kick = [&](int j, const double* const* a) {
    const long o = static_cast<long>(j) * nx;
    ctx.spans.for_updated_row(j, [&](int i0, int i1) {
      for (int c = 0; c < 3; ++c) {
        for (int i = i0; i < i1; ++i) {
          vo.c[c][o + i] = (vp.c[c][o + i] - 0.5 * h * acc.c[c][o + i]) + 0.5 * h * a[c][i];
        }
      }
      ws.row_updates[j] += i1 - i0;
    });
    note_row_speeds(ctx.spans, nx, vo, j, ws);
    store(j, a);
  };
  evaluate(ctx, ws, ws.x_out, ws.v_pred, kick);
  ws.row_speeds_valid = true;
  finish_step(ctx, ws, x, v, h);
  ws.accel_valid = true;
}

// Dormand-Prince 5(4) tableau.
constexpr int kStages = 7;
constexpr double kC[kStages] = {0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0};
constexpr double kA[kStages][kStages - 1] = {
    {},
    {1.0 / 5.0},
    {3.0 / 40.0, 9.0 / 40.0},
    {44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0},
    {19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0},
    {9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0},
    {35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0},  // = b
};
// b - b_hat: the difference of the 5th- and 4th-order solutions.
constexpr double kE[kStages] = {71.0 / 57600.0,      0.0,          -71.0 / 16695.0, 71.0 / 1920.0,
                                -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0};

}  // namespace

void evaluate_accelerations(const StepContext& ctx, Workspace& ws, const Field3& x, const Field3& v, Field3& a) {
  auto store = row_store(a, ctx.model.nx);
  evaluate(ctx, ws, x, v, store);
}

void place_pins(const StepContext& ctx, Field3& x, Field3& v, double tau) {
  for (const Pin& pin : ctx.pins) {
    x.row(pin.particle) = (pin.position + tau * pin.velocity).transpose().array();
    v.row(pin.particle) = pin.velocity.transpose().array();
  }
}

void finish_step(const StepContext& ctx, Workspace& ws, Field3& x, Field3& v, double tau) {
  place_pins(ctx, ws.x_out, ws.v_out, tau);
  // A cut cloth's absent particles stay where they are, at rest: the update loops skip them, so
  // the buffer that becomes the state holds an older state's rows (or none) there.
  if (ctx.model.cut) {
    for (int p : ctx.model.cut->absent) {
      ws.x_out.row(p) = x.row(p);
      ws.v_out.row(p).setZero();
    }
  }
  x.swap(ws.x_out);
  v.swap(ws.v_out);
  ++ctx.counters.steps;
  for (long& updated : ws.row_updates) {  // what the update loops really did
    ctx.counters.integrated_particles += static_cast<std::uint64_t>(updated);
    updated = 0;
  }
  ctx.counters.pin_updates += ctx.pins.size();
}

void step_fixed(Method method, const StepContext& ctx, Workspace& ws, Field3& x, Field3& v, double h) {
  switch (method) {
    case Method::explicit_euler:
      return step_euler(ctx, ws, x, v, h, false);
    case Method::symplectic_euler:
      return step_euler(ctx, ws, x, v, h, true);
    case Method::velocity_verlet:
      return step_verlet(ctx, ws, x, v, h);
    case Method::rk4:
      return step_rk4(ctx, ws, x, v, h);
    case Method::dopri5:          // adaptive: see step_dopri5
    case Method::backward_euler:  // implicit: see implicit.hpp
    case Method::bdf2:
    case Method::implicit_midpoint:
      break;
  }
}

TrialStep step_dopri5(const StepContext& ctx, Workspace& ws, Field3& x, Field3& v, double h, double tol,
                      double& h_next) {
  const int nx = ctx.model.nx;
  const int ny = ctx.model.ny;
  std::fill(ws.row_updates.begin(), ws.row_updates.end(), 0L);  // a rejected try updates nothing
  // Stage s runs on X_s = x + h sum_m a_sm V_m, V_s = v + h sum_m a_sm A_m, with V_0 = v, and
  // stores its accelerations in stage_a[s]; the last stage is the new state (FSAL).
  if (!ws.fsal_valid) {
    auto sink = row_store(ws.stage_a[0], nx);
    evaluate(ctx, ws, x, v, sink);
  }
  ws.stage_v[0] = v;
  for (int s = 1; s < kStages; ++s) {
    for_updated_runs(ctx, [&](int begin, int end) {
      for (int c = 0; c < 3; ++c) {
        const double* __restrict x0 = x.col(c).data();
        const double* __restrict v0 = v.col(c).data();
        double* __restrict xs = ws.xs.col(c).data();
        double* __restrict vs = ws.stage_v[s].col(c).data();
        for (int i = begin; i < end; ++i) {
          xs[i] = 0.0;
          vs[i] = 0.0;
        }
        for (int m = 0; m < s; ++m) {  // accumulate a_sm V_m and a_sm A_m, stage by stage
          const double* __restrict vm = ws.stage_v[m].col(c).data();
          const double* __restrict am = ws.stage_a[m].col(c).data();
          const double a = kA[s][m];
          for (int i = begin; i < end; ++i) {
            xs[i] += a * vm[i];
            vs[i] += a * am[i];
          }
        }
        for (int i = begin; i < end; ++i) {
          xs[i] = x0[i] + h * xs[i];
          vs[i] = v0[i] + h * vs[i];
        }
      }
      if (s == kStages - 1) ws.row_updates[begin / nx] += end - begin;  // the new state
    });
    place_pins(ctx, ws.xs, ws.stage_v[s], kC[s] * h);
    auto sink = row_store(ws.stage_a[s], nx);
    evaluate(ctx, ws, ws.xs, ws.stage_v[s], sink);
  }
  // Error estimate e = h sum_m (b_m - b_hat_m) k_m, scaled by tol (1 + |y|), RMS over every
  // free component; row sums are added in row order so the result is independent of bands.
  auto error_rows = [&](int t) {
    const auto [r0, r1] = band_rows(t, ctx.bands, ny);
    for (int j = r0; j < r1; ++j) {
      double sum = 0.0;
      ctx.spans.for_row(j, [&](int i0, int i1) {
        for (int c = 0; c < 3; ++c) {
          for (int i = j * nx + i0; i < j * nx + i1; ++i) {
            double ex = 0.0, ev = 0.0;
            for (int m = 0; m < kStages; ++m) {
              ex += kE[m] * ws.stage_v[m].col(c).data()[i];
              ev += kE[m] * ws.stage_a[m].col(c).data()[i];
            }
            const double sx = tol * (1.0 + std::max(std::abs(x.col(c).data()[i]), std::abs(ws.xs.col(c).data()[i])));
            const double sv =
                tol * (1.0 + std::max(std::abs(v.col(c).data()[i]), std::abs(ws.stage_v[6].col(c).data()[i])));
            sum += (h * ex / sx) * (h * ex / sx) + (h * ev / sv) * (h * ev / sv);
          }
        }
      });
      ws.row_sums[j] = sum;
    }
  };
  parallel_for(ctx.executor, ctx.bands, error_rows);
  double total = 0.0;
  for (double r : ws.row_sums) total += r;
  const double components = std::max(1.0, 6.0 * static_cast<double>(ctx.spans.free_count()));
  const double error = std::sqrt(total / components);
  if (!std::isfinite(error)) {
    h_next = h;
    return TrialStep::non_finite;
  }
  // Standard controller: h_next = h * clamp(0.9 error^(-1/5), 0.2, 5).
  const double factor = error > 0.0 ? 0.9 * std::pow(error, -0.2) : 5.0;
  h_next = h * std::clamp(factor, 0.2, 5.0);
  if (!(error <= 1.0)) {
    ++ctx.counters.rejected_steps;
    ws.fsal_valid = true;  // stage_a[0] still belongs to (x, v)
    return TrialStep::rejected;
  }
  ws.x_out.swap(ws.xs);
  ws.v_out.swap(ws.stage_v[6]);
  ws.stage_a[0].swap(ws.stage_a[6]);
  finish_step(ctx, ws, x, v, h);
  ws.fsal_valid = true;
  return TrialStep::accepted;
}

}  // namespace drape::detail
