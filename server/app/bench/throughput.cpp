// The throughput suite: what a particle-step costs, how the cost grows with the cloth, and how
// close it comes to what the machine allows.
//
// Each case steps scenes::hanging_cloth(n) (n x n, two top corners pinned, sleep off) with a
// fixed step h, half of RK4's stable-step estimate for the cloth, the same for every method (as
// drape_core_bench does), in frames of 8 steps; dopri5 (tolerance 1e-6) adapts its step and is
// counted per accepted step. "loaded" adds viscous wind and two spheres below the cloth (one
// overlapping it, so its particles are tested, and one far away, culled). After one warm-up
// frame the state is saved; before every batch it is restored and stepped once, outside the
// timed region (restore() drops the cached accelerations and the next step rebuilds them), so
// every batch does the same work on the same motion.
//
// Timing: batches of 8 frames (1 for explicit Euler, unstable at this h: a longer run would
// time arithmetic on overflowing numbers), the 1-thread and the 2-thread simulation taking
// turns, until each has been timed for the case's budget and at least kMinBatches times. A
// busy machine (other processes, a virtual machine's neighbours) only ever adds time to the
// same work, so the cost is the best batch's; the median batch is reported beside it to show
// the spread. Taking turns puts both thread counts in the same state of the machine, so their
// ratio is fair even when the machine's speed drifts.
//
// The machine's ceiling: a STREAM-style triad a = b + s c over three 64 MiB arrays (24 bytes
// per element moved), on 1 and 2 threads, best of 5. A force evaluation must at least read the
// state (x, v: 48 bytes per particle) and write the accelerations (24 bytes); at the measured
// bandwidth that bounds a cloth that does not fit in cache to
// floor = 72 bytes * evaluations per step / bandwidth per particle-step, and
// floor / measured is the fraction of the memory-bound speed reached (above 1: the cloth fits
// in cache).

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <numeric>
#include <thread>
#include <vector>

#include "drape/core/scenes.hpp"
#include "drape/core/simulation.hpp"
#include "suites.hpp"
#include "thread_pool.hpp"

namespace drape::bench {
namespace {

using Clock = std::chrono::steady_clock;

constexpr int kStepsPerFrame = 8;
constexpr double kBytesPerEvaluation = 72.0;  // per particle: read x, v; write a

// Memory bandwidth of a triad on `threads` threads, bytes/s, best of 5 passes.
double triad_bandwidth(int threads) {
  const std::size_t n = (64u << 20) / sizeof(double);
  std::vector<double> a(n, 0.0), b(n, 1.0), c(n, 2.0);
  double best = 0.0;
  for (int pass = 0; pass < 5; ++pass) {
    const auto start = Clock::now();
    std::vector<std::thread> workers;
    for (int t = 0; t < threads; ++t)
      workers.emplace_back([&, t] {
        const std::size_t lo = n * t / threads, hi = n * (t + 1) / threads;
        for (std::size_t i = lo; i < hi; ++i) a[i] = b[i] + 3.0 * c[i];
      });
    for (std::thread& w : workers) w.join();
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    best = std::max(best, 24.0 * static_cast<double>(n) / seconds);
  }
  if (a[n / 2] != 7.0) return 0.0;  // keeps the loop from being optimised away
  return best;
}

constexpr int kFramesPerBatch = 8;
constexpr int kMinBatches = 5;

struct Cost {
  double ns_per_particle_step = 0.0;         // the best batch's
  double median_ns_per_particle_step = 0.0;  // the median batch's
  double realtime_factor = 0.0;              // simulated time / wall time, of the best batch
  double evaluations_per_step = 0.0;
  double h = 0.0;  // s
};

// One case's simulation on a given number of threads, timed a batch at a time.
class TimedCloth {
 public:
  TimedCloth(Method method, int n, int threads, bool loaded) : m_n(n) {
    const ClothSpec spec = [&] {
      ClothSpec s = scenes::hanging_cloth(n);
      if (loaded) s.forces.wind = Wind{WindModel::viscous, Vec3(0.0, 0.0, 3.0), 1e-3};
      return s;
    }();
    const ClothId id = m_sim.add_cloth(spec);
    if (loaded) {
      Obstacle near, far;
      near.center = Vec3(0.0, 0.1, 0.2);
      near.radius = 0.25;
      far.center = Vec3(10.0, 10.0, 10.0);
      m_sim.add_obstacle(near);
      m_sim.add_obstacle(far);
    }
    m_sim.set_sleep(SleepSettings{false});
    m_sim.set_health_limits(HealthLimits::unlimited());  // explicit Euler is unstable at h: keep it stepping
    if (threads > 1) {
      m_pool = std::make_unique<ThreadPool>(threads);
      m_sim.set_executor(m_pool.get(), 0);
    }
    Stepping stepping;
    m_sim.set_stepping(stepping);  // RK4: its estimate sets h for every method
    stepping.method = method;
    stepping.dt = 0.5 * m_sim.stability(id).stable_dt;
    stepping.auto_dt = false;
    m_sim.set_stepping(stepping);
    m_h = stepping.dt;
    m_sim.advance(kStepsPerFrame * m_h);  // warm-up
    m_saved = m_sim.snapshot();
    m_frames = method == Method::explicit_euler ? 1 : kFramesPerBatch;
  }

  // Times one batch of frames from the saved state. Every batch does the same steps.
  void batch() {
    m_sim.restore(*m_saved);
    m_sim.advance(m_h);  // rebuilds the caches restore() dropped, untimed
    const WorkCounters before = m_sim.counters();
    const auto start = Clock::now();
    for (int f = 0; f < m_frames; ++f) m_sim.advance(kStepsPerFrame * m_h);
    m_seconds.push_back(std::chrono::duration<double>(Clock::now() - start).count());
    m_steps = m_sim.counters().steps - before.steps;
    m_evaluations = m_sim.counters().force_evaluations - before.force_evaluations;
  }
  double timed_seconds() const { return std::accumulate(m_seconds.begin(), m_seconds.end(), 0.0); }
  int batches() const { return static_cast<int>(m_seconds.size()); }

  Cost cost() const {
    std::vector<double> sorted = m_seconds;
    std::sort(sorted.begin(), sorted.end());
    const std::size_t middle = sorted.size() / 2;
    const double median = sorted.size() % 2 == 1 ? sorted[middle] : 0.5 * (sorted[middle - 1] + sorted[middle]);
    const double particle_steps = static_cast<double>(m_steps) * m_n * m_n;
    Cost c;
    c.ns_per_particle_step = 1e9 * sorted.front() / particle_steps;
    c.median_ns_per_particle_step = 1e9 * median / particle_steps;
    c.realtime_factor = m_frames * kStepsPerFrame * m_h / sorted.front();
    c.evaluations_per_step = static_cast<double>(m_evaluations) / static_cast<double>(m_steps);
    c.h = m_h;
    return c;
  }

 private:
  std::unique_ptr<ThreadPool> m_pool;  // declared before the simulation, which uses it
  Simulation m_sim;
  std::shared_ptr<const Simulation::Snapshot> m_saved;
  int m_n = 0;
  double m_h = 0.0;
  int m_frames = kFramesPerBatch;  // per batch
  std::vector<double> m_seconds;   // wall time of each batch
  std::uint64_t m_steps = 0, m_evaluations = 0;  // per batch
};

// The cost on 1 and 2 threads (index 1, 2), their batches taking turns for `seconds` each.
std::array<Cost, 3> measure(Method method, int n, bool loaded, double seconds) {
  TimedCloth one(method, n, 1, loaded), two(method, n, 2, loaded);
  while (one.timed_seconds() < seconds || two.timed_seconds() < seconds || one.batches() < kMinBatches ||
         two.batches() < kMinBatches) {
    one.batch();
    two.batch();
  }
  return {Cost{}, one.cost(), two.cost()};
}

}  // namespace

SuiteResult throughput_suite(const BenchOptions& o) {
  SuiteResult result;
  const std::vector<int> sizes = o.quick ? std::vector<int>{16, 64, 128} : std::vector<int>{16, 32, 64, 128, 256, 512};
  // The explicit methods: a step of each costs a fixed number of force evaluations, which this
  // suite measures per particle. (An implicit step's cost is its Newton iterations' and linear
  // solves', measured by the core benchmark's BM_ImplicitFrame.)
  std::vector<Method> methods{Method::symplectic_euler, Method::rk4};
  if (!o.quick) {
    methods.clear();
    for (Method m : all_methods()) {
      if (!is_implicit(m)) methods.push_back(m);
    }
  }
  const double seconds = o.quick ? 0.05 : 0.3;  // timed per case and thread count, at least
  progress(o, "throughput: memory bandwidth (triad over 3 x 64 MiB)");
  const double bandwidth[3] = {0.0, triad_bandwidth(1), triad_bandwidth(2)};
  Table ceiling("throughput_machine", "throughput: the machine's memory bandwidth (triad, best of 5)",
                {{"threads"}, {"GB_per_s", 3}});
  for (int t : {1, 2}) ceiling.add({static_cast<long>(t), bandwidth[t] / 1e9});

  Table table("throughput",
              "throughput: ns per particle-step, best and median batch (h = half of RK4's stable step; loaded = wind "
              "and two spheres)",
              {{"method"},
               {"n"},
               {"particles"},
               {"threads"},
               {"scene"},
               {"h_s", 3},
               {"ns_per_particle_step", 3},
               {"median_ns_per_particle_step", 3},
               {"realtime_factor", 3},
               {"speedup_2t", 3},
               {"memory_floor_fraction", 2}});
  Plot plot("throughput", "cost per particle-step (plain scene; dashed: 2 threads)", "particles",
            "ns per particle-step");
  nlohmann::json figures = nlohmann::json::object();
  const int total = static_cast<int>(sizes.size() * methods.size() * 2);
  int done = 0;
  for (Method method : methods) {
    Series one(std::string(method_name(method)) + " 1t"), two(std::string(method_name(method)) + " 2t", true, true);
    one.colour = two.colour = static_cast<int>(method);
    std::vector<double> particles, wall_per_step;
    for (int n : sizes) {
      for (bool loaded : {false, true}) {
        progress(o, "throughput: %s %d x %d, 1 and 2 threads, %s (%d/%d)", std::string(method_name(method)).c_str(), n,
                 n, loaded ? "loaded" : "plain", ++done, total);
        const std::array<Cost, 3> by_threads = measure(method, n, loaded, seconds);
        for (int threads : {1, 2}) {
          const Cost& c = by_threads[threads];
          const double floor_ns = 1e9 * kBytesPerEvaluation * c.evaluations_per_step / bandwidth[threads];
          table.add({std::string(method_name(method)), static_cast<long>(n), static_cast<long>(n) * n,
                     static_cast<long>(threads), std::string(loaded ? "loaded" : "plain"), c.h, c.ns_per_particle_step,
                     c.median_ns_per_particle_step, c.realtime_factor,
                     threads == 2 ? by_threads[1].ns_per_particle_step / c.ns_per_particle_step : NAN,
                     floor_ns / c.ns_per_particle_step});
        }
        if (!loaded) {
          one.x.push_back(static_cast<double>(n) * n), one.y.push_back(by_threads[1].ns_per_particle_step);
          two.x.push_back(static_cast<double>(n) * n), two.y.push_back(by_threads[2].ns_per_particle_step);
          if (n >= 64) {
            particles.push_back(static_cast<double>(n) * n);
            wall_per_step.push_back(by_threads[1].ns_per_particle_step * n * n);
          }
          if (method == Method::rk4 && n == 128)
            figures["rk4_128"] = {
                {"ns_per_particle_step_1t", by_threads[1].ns_per_particle_step},
                {"ns_per_particle_step_2t", by_threads[2].ns_per_particle_step},
                {"median_ns_per_particle_step_1t", by_threads[1].median_ns_per_particle_step},
                {"median_ns_per_particle_step_2t", by_threads[2].median_ns_per_particle_step},
                {"speedup_2t", by_threads[1].ns_per_particle_step / by_threads[2].ns_per_particle_step}};
        }
      }
    }
    // How the cost of a step grows with the particle count N (from 64 x 64 on): the exponent p
    // of wall ~ N^p; 1 is linear.
    if (particles.size() >= 2) {
      double sx = 0, sy = 0, sxx = 0, sxy = 0;
      for (std::size_t k = 0; k < particles.size(); ++k) {
        const double lx = std::log(particles[k]), ly = std::log(wall_per_step[k]);
        sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly;
      }
      const double m = static_cast<double>(particles.size());
      figures["growth_exponent"][std::string(method_name(method))] = (m * sxy - sx * sy) / (m * sxx - sx * sx);
    }
    plot.series.push_back(std::move(one));
    plot.series.push_back(std::move(two));
  }
  plot.log_x = true;
  plot.log_y = true;
  Table growth("throughput_growth", "throughput: cost of a step against N particles, wall ~ N^p (from 64 x 64 on)",
               {{"method"}, {"exponent_p", 3}});
  for (const auto& [method, p] : figures["growth_exponent"].items()) growth.add({method, p.get<double>()});
  figures["bandwidth_GB_s"] = {{"1t", bandwidth[1] / 1e9}, {"2t", bandwidth[2] / 1e9}};
  result.plots.push_back(std::move(plot));
  result.tables = {std::move(ceiling), std::move(table), std::move(growth)};
  result.figures = std::move(figures);
  return result;
}

}  // namespace drape::bench
