// Stepping cost of the simulation core.
//
// BM_Step/<method>/<n>/threads:<t> (the explicit methods) steps drape::scenes::hanging_cloth(n) (n x n particles, two
// top corners pinned, sleep disabled) on t threads, with the same fixed dt for every method:
// half of RK4's stable-step estimate for that cloth. One timed iteration is one frame,
// sim.advance(kStepsPerFrame * dt): that many steps for the fixed-step methods, so the
// per-frame checks (strain, last good state) are amortised as in a real run; dopri5
// (tolerance 1e-6) adapts its step, so it is counted per accepted step. Warm-up steps
// before timing are excluded, and every few iterations (restore_interval) the post-warm-up
// snapshot is restored outside the timed region, so every batch measures the same state (and
// explicit Euler, unstable at this dt, never gets far). Items processed are particle-steps
// (accepted steps * n * n; of a cut cloth, its present particles). ns_per_particle_step is the
// time per particle-step: an inverted rate, so its value is in seconds and the console prints it
// with a prefix, e.g. "54.1ns".
//
// BM_StepFabric/rk4/<n>/threads:<t> is BM_Step on the same cloth given as the default fabric
// (lattice bending, no flex springs, buckling structural springs): the cost of a fabric's step
// against the seed's springs. BM_StepFabricLinear is the same fabric without buckling: the two
// differ by buckling's cost where little is compressed (a row of springs none of which is past
// its onset skips the buckling law). BM_StepFabricCompressed starts the buckling fabric
// compressed by 10 % along u, every u spring past its onset: the most buckling costs.
// BM_StepFabricDisc is the buckling fabric cut to the lattice's inscribed disc (pinned at its top
// row's ends), its particle-steps counted over the present particles only: what a cut cloth pays
// per particle of its own for the lattice it keeps and the weights it multiplies by.
//
// BM_ImplicitFrame/<method>/<n> times one frame of the stiff reference cloth at one implicit step
// per frame (bm_implicit_frame), with its Newton and linear-algebra work per frame as counters;
// BM_ImplicitFrameCG is the same with the linear solves by conjugate gradients (cg_tolerance
// 1e-3), and BM_LinearizedEuler/<n> is the production solvers' step on it: backward Euler, one
// Newton iteration taken as it is, conjugate gradients stopped at 1e-2.
//
// BM_LinearSystem/<part>/<n> times the linear algebra of one Newton iteration of that cloth's
// backward Euler step (h = 1/60 s) at n x n, on the matrix at a stretched, rippled state and the
// right-hand side M h a there: `fill` assembles A, `factor` fills and factors it (sparse LDL^T),
// `solve` solves with the factorisation, `cg:1e-2` and `cg:1e-6` fill A, precondition it and
// solve by conjugate gradients to that relative residual (counter: its iterations).
//
// BM_StableStepEstimate/<method>/128 times drape::estimate_stability for the 128 x 128 hanging
// cloth, which the core runs on every parameter change.

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "drape/core/accelerations.hpp"
#include "drape/core/scenes.hpp"
#include "drape/core/simulation.hpp"
#include "drape/core/stability.hpp"
#include "jacobian.hpp"
#include "lattice_system.hpp"
#include "steady_clock.hpp"
#include "thread_pool.hpp"

namespace {

constexpr int kWarmUpSteps = 16;
constexpr int kStepsPerFrame = 8;
constexpr double kDopriTolerance = 1e-6;

// Timed frames between restores of the snapshot. A restore reallocates the step buffers, which
// then start cold, so restores are rare: every 64 frames (0.1 s of simulated time). Explicit
// Euler is unstable at this dt (its stiffest mode grows by about sqrt(3) per step): the cloth
// diverges some 30 steps after its flat start, so its batches stop well before that.
int restore_interval(drape::Method method) { return method == drape::Method::explicit_euler ? 1 : 64; }

// The cloth's make-up: the seed's per-spring material, or the default fabric with or without
// buckling.
enum class MakeUp { springs, fabric, linear_fabric, compressed_fabric, disc_fabric };

void bm_step(benchmark::State& state, drape::Method method, int n, int threads, MakeUp make_up) {
  std::optional<drape::ThreadPool> pool;  // declared before the simulation, which uses it
  drape::Simulation sim;
  drape::ClothSpec spec = drape::scenes::hanging_cloth(n);
  if (make_up != MakeUp::springs) {
    spec.fabric = drape::Fabric{};
    spec.fabric->buckling = make_up != MakeUp::linear_fabric;
  }
  if (make_up == MakeUp::disc_fabric) {
    drape::ClothShape disc;
    disc.kind = drape::ShapeKind::disc;
    disc.radius = 0.5 * spec.width;
    spec.shape = disc;
  }
  const drape::ClothId id = sim.add_cloth(spec);
  if (make_up == MakeUp::compressed_fabric) {
    drape::Field3 x = sim.positions(id);
    x.col(0) *= 0.9;  // the cloth is centred on x = 0
    sim.unpin_all(id);
    sim.set_state(id, x, sim.velocities(id));
    sim.pin_at_rest(
        id, drape::pin_preset_particles(spec.pins, drape::make_cloth_model(spec)));  // the corners where they are now
  }
  sim.set_sleep(drape::SleepSettings{false});
  if (threads > 1) {
    pool.emplace(threads);
    sim.set_executor(&*pool, 0);
  }
  drape::Stepping stepping;
  stepping.method = drape::Method::rk4;
  sim.set_stepping(stepping);
  stepping.method = method;
  stepping.dt = 0.5 * sim.stability(id).stable_dt;
  stepping.auto_dt = false;  // a fixed step: no re-estimates as the cloth stretches
  stepping.tolerance = kDopriTolerance;
  sim.set_stepping(stepping);
  const double dt = stepping.dt;

  for (int k = 0; k < kWarmUpSteps; ++k) sim.advance(dt);
  const auto snap = sim.snapshot();
  // restore() drops the cached accelerations (velocity Verlet, dopri5's first stage); one
  // untimed step rebuilds them, so every batch starts from the same state and caches.
  const auto start_batch = [&] {
    sim.restore(*snap);
    sim.advance(dt);
  };
  start_batch();

  const int interval = restore_interval(method);
  bool diverged = false;
  std::uint64_t steps = 0;  // accepted steps inside the timed region
  int batch_iterations = 0;
  for (auto _ : state) {
    if (batch_iterations == interval) {
      state.PauseTiming();
      diverged = diverged || sim.health(id).diverged;
      start_batch();
      batch_iterations = 0;
      state.ResumeTiming();
    }
    const std::uint64_t before = sim.counters().steps;
    sim.advance(kStepsPerFrame * dt);
    steps += sim.counters().steps - before;
    ++batch_iterations;
  }
  if (diverged || sim.health(id).diverged) {
    state.SkipWithError("the cloth diverged during timing");
    return;
  }
  const auto particle_steps = static_cast<std::int64_t>(steps) * sim.model(id).present_count();
  state.SetItemsProcessed(particle_steps);
  state.counters["ns_per_particle_step"] = benchmark::Counter(
      static_cast<double>(particle_steps), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["grid"] = n;
}

void bm_stable_step_estimate(benchmark::State& state, drape::Method method, int n) {
  const drape::ClothModel model = drape::make_cloth_model(drape::scenes::hanging_cloth(n));
  for (auto _ : state) {
    benchmark::DoNotOptimize(drape::estimate_stability(model, method));
  }
  state.counters["grid"] = n;
}

// One frame (1/60 s) of the stiff reference cloth of drape bench precision (1 m, 0.13 kg/m^2,
// every spring type k = 2e3 N/m at 1 % of critical, pinned at two corners) at one implicit step
// per frame, from the state after 30 frames, restored every 10 frames. Counters per frame:
// Newton iterations, factorisations, steps (a step retried in halves counts its halves) and the
// milliseconds of linear algebra (assembly, factorisation, solves).
drape::ClothSpec stiff_reference_cloth(int n) {
  return drape::scenes::swinging_cloth(n, 2e3, 0.13 / (static_cast<double>(n) * n), 0.01);
}

void bm_implicit_frame(benchmark::State& state, drape::Stepping stepping, int n) {
  drape::Simulation sim;
  const drape::SteadyClock clock;
  sim.set_clock(&clock);
  sim.add_cloth(stiff_reference_cloth(n));
  sim.set_sleep(drape::SleepSettings{false});
  stepping.substeps = 1;
  sim.set_stepping(stepping);
  for (int f = 0; f < 30; ++f) sim.advance(1.0 / 60.0);
  const auto snap = sim.snapshot();
  sim.reset_counters();
  int frames = 0;
  for (auto _ : state) {
    if (frames % 10 == 0) {
      state.PauseTiming();
      sim.restore(*snap);
      state.ResumeTiming();
    }
    sim.advance(1.0 / 60.0);
    ++frames;
  }
  const drape::WorkCounters& c = sim.counters();
  const auto per_frame = [&](double x) { return benchmark::Counter(x / frames); };
  state.counters["newton_iterations"] = per_frame(static_cast<double>(c.newton_iterations));
  state.counters["factorizations"] = per_frame(static_cast<double>(c.factorizations));
  state.counters["steps"] = per_frame(static_cast<double>(c.steps));
  state.counters["linear_ms"] = per_frame(1e3 * c.linear_seconds);
  if (stepping.linear_solver == drape::LinearSolver::cg) {
    state.counters["cg_iterations"] = per_frame(static_cast<double>(c.cg_iterations));
  }
  state.counters["grid"] = n;
}

enum class LinearPart { fill, factor, solve, cg };

void bm_linear_system(benchmark::State& state, LinearPart part, int n, double cg_tolerance) {
  const drape::ClothSpec spec = stiff_reference_cloth(n);
  const drape::ClothModel model = drape::make_cloth_model(spec);
  const int count = model.particle_count();
  drape::Field3 x = drape::initial_positions(spec) * 1.01;              // 1 % stretch
  for (int p = 0; p < count; ++p) x(p, 1) += 0.003 * std::sin(1.7 * p);  // rippled out of its plane
  const double h = 1.0 / 60.0;
  std::vector<char> fixed(count, 0);
  for (const int p : drape::pin_preset_particles(spec.pins, model)) fixed[p] = 1;
  drape::detail::LatticeSystem system;
  system.shape(model.nx, model.ny, {});
  const auto fill = [&] {
    system.begin(fixed, model.mass);
    drape::detail::assemble_step_matrix(model, x, h, nullptr, part == LinearPart::cg, system);
  };
  drape::Field3 a;
  drape::accelerations(model, x, drape::Field3::Zero(count, 3), a);
  Eigen::VectorXd rhs(3 * count);
  for (int p = 0; p < count; ++p) {
    for (int c = 0; c < 3; ++c) rhs[3 * p + c] = fixed[p] ? 0.0 : model.particle_mass(p) * h * a(p, c);
  }
  fill();
  if (part == LinearPart::solve && !system.factor()) state.SkipWithError("the matrix does not factor");
  Eigen::VectorXd y;
  std::uint64_t iterations = 0;
  for (auto _ : state) {
    switch (part) {
      case LinearPart::fill:
        fill();
        break;
      case LinearPart::factor:
        fill();
        benchmark::DoNotOptimize(system.factor());
        break;
      case LinearPart::solve:
        y = rhs;
        system.solve(y);
        break;
      case LinearPart::cg:
        fill();
        system.precondition();
        y = rhs;
        iterations += static_cast<std::uint64_t>(system.solve_iteratively(y, cg_tolerance));
        break;
    }
    benchmark::ClobberMemory();
  }
  if (part == LinearPart::cg)
    state.counters["cg_iterations"] = static_cast<double>(iterations) / static_cast<double>(state.iterations());
  state.counters["unknowns"] = 3.0 * count;
}

void register_benchmarks() {
  // The explicit methods per particle-step (BM_ImplicitFrame measures the implicit ones per frame).
  for (const drape::Method method : drape::all_methods()) {
    if (drape::is_implicit(method)) continue;
    const std::string method_name(drape::method_name(method));
    for (const int n : {32, 64, 128, 256}) {
      for (const int threads : {1, 2}) {
        const std::string name =
            "BM_Step/" + method_name + "/" + std::to_string(n) + "/threads:" + std::to_string(threads);
        auto* b = benchmark::RegisterBenchmark(
            name.c_str(), [=](benchmark::State& state) { bm_step(state, method, n, threads, MakeUp::springs); });
        b->Unit(benchmark::kMicrosecond);
        if (threads > 1) b->UseRealTime();
      }
    }
  }
  for (const auto& [prefix, make_up] :
       {std::pair{"BM_StepFabric", MakeUp::fabric}, std::pair{"BM_StepFabricLinear", MakeUp::linear_fabric},
        std::pair{"BM_StepFabricCompressed", MakeUp::compressed_fabric},
        std::pair{"BM_StepFabricDisc", MakeUp::disc_fabric}}) {
    for (const int n : {64, 128, 256}) {
      for (const int threads : {1, 2}) {
        const std::string name = std::string(prefix) + "/rk4/" + std::to_string(n) + "/threads:" + std::to_string(threads);
        auto* b = benchmark::RegisterBenchmark(name.c_str(), [=, make_up = make_up](benchmark::State& state) {
          bm_step(state, drape::Method::rk4, n, threads, make_up);
        });
        b->Unit(benchmark::kMicrosecond);
        if (threads > 1) b->UseRealTime();
      }
    }
  }
  for (const drape::LinearSolver solver : drape::all_linear_solvers()) {
    const bool cg = solver == drape::LinearSolver::cg;
    for (const drape::Method method :
         {drape::Method::backward_euler, drape::Method::bdf2, drape::Method::implicit_midpoint}) {
      for (const int n : {16, 32, 64}) {
        drape::Stepping stepping;
        stepping.method = method;
        stepping.linear_solver = solver;
        const std::string name = std::string(cg ? "BM_ImplicitFrameCG/" : "BM_ImplicitFrame/") +
                                 std::string(drape::method_name(method)) + "/" + std::to_string(n);
        benchmark::RegisterBenchmark(name.c_str(), [=](benchmark::State& state) {
          bm_implicit_frame(state, stepping, n);
        })->Unit(benchmark::kMillisecond);
      }
    }
  }
  for (const int n : {32, 64, 128}) {
    drape::Stepping linearized;
    linearized.method = drape::Method::backward_euler;
    drape::use_linearised_step(linearized);
    const std::string name = "BM_LinearizedEuler/" + std::to_string(n);
    benchmark::RegisterBenchmark(name.c_str(), [=](benchmark::State& state) {
      bm_implicit_frame(state, linearized, n);
    })->Unit(benchmark::kMillisecond);
  }
  const std::vector<std::tuple<std::string, LinearPart, double>> parts{{"fill", LinearPart::fill, 0.0},
                                                                       {"factor", LinearPart::factor, 0.0},
                                                                       {"solve", LinearPart::solve, 0.0},
                                                                       {"cg:1e-2", LinearPart::cg, 1e-2},
                                                                       {"cg:1e-6", LinearPart::cg, 1e-6}};
  for (const auto& [label, part, tolerance] : parts) {
    for (const int n : {32, 64, 128, 256}) {
      const std::string name = "BM_LinearSystem/" + label + "/" + std::to_string(n);
      benchmark::RegisterBenchmark(name.c_str(), [=, part = part, tolerance = tolerance](benchmark::State& state) {
        bm_linear_system(state, part, n, tolerance);
      })->Unit(benchmark::kMillisecond);
    }
  }
  for (const drape::Method method : drape::all_methods()) {
    if (drape::is_implicit(method)) continue;  // no estimate to compute
    const std::string name = "BM_StableStepEstimate/" + std::string(drape::method_name(method)) + "/128";
    benchmark::RegisterBenchmark(name.c_str(), [=](benchmark::State& state) {
      bm_stable_step_estimate(state, method, 128);
    })->Unit(benchmark::kMicrosecond);
  }
}

}  // namespace

int main(int argc, char** argv) {
  register_benchmarks();
  // A default minimum time of 0.2 s per benchmark keeps the suite to a few minutes on two
  // cores; a --benchmark_min_time given on the command line comes later and wins. (Setting
  // MinTime() per benchmark instead would append "/min_time:0.200" to every name.)
  std::vector<char*> args(argv, argv + argc);
  char default_min_time[] = "--benchmark_min_time=0.2";
  args.insert(args.begin() + 1, default_min_time);
  int args_count = static_cast<int>(args.size());
  benchmark::Initialize(&args_count, args.data());
  if (benchmark::ReportUnrecognizedArguments(args_count, args.data())) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
