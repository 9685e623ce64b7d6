#include "run_command.hpp"

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <memory>

#include "drape/core/scenes.hpp"
#include "drape/core/simulation.hpp"
#include "thread_pool.hpp"

namespace drape {

void add_run_command(CLI::App& app, RunOptions& options) {
  CLI::App* run = app.add_subcommand("run",
                                     "Simulate the default scene (a cloth hanging from two pins) "
                                     "as fast as possible and print a summary");
  run->add_option("--seconds", options.seconds, "Simulated time, s")->check(CLI::Range(0.0, 1e6));
  run->add_option("--size", options.size, "Particles per side of the cloth")->check(CLI::Range(2, 4096));
  std::vector<std::string> methods;
  for (Method m : all_methods()) methods.emplace_back(method_name(m));
  run->add_option("--method", options.method, "Integrator")->check(CLI::IsMember(methods));
  run->add_option("--dt", options.dt, "Largest time step, s")->check(CLI::Range(1e-9, 1.0));
  run->add_flag("--fixed-dt", options.fixed_dt,
                "Step exactly --dt, not capped by the stable-step estimate (which may diverge)");
  run->add_option("--rate", options.rate, "Frames per simulated second")->check(CLI::Range(1.0, 10000.0));
  run->add_option("--threads", options.threads, "Threads for the force evaluation")->check(CLI::Range(1, 64));
  run->add_option("--material", options.material, "Material preset")->check(CLI::IsMember(material_preset_names()));
  run->callback([&options] {
    const int code = run_simulation(options);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

int run_simulation(const RunOptions& options) {
  std::unique_ptr<ThreadPool> pool;  // outlives the simulation that uses it
  Simulation sim;
  ClothSpec spec = scenes::hanging_cloth(options.size);
  spec.material = *material_preset(options.material);
  const ClothId cloth = sim.add_cloth(spec);
  Stepping stepping;
  stepping.method = *parse_method(options.method);
  stepping.dt = options.dt;
  stepping.auto_dt = !options.fixed_dt;
  sim.set_stepping(stepping);
  sim.set_sleep(SleepSettings{false});  // measure the stepping itself
  if (options.threads > 1) {
    pool = std::make_unique<ThreadPool>(options.threads);
    sim.set_executor(pool.get(), 0);
  }

  const int frames = static_cast<int>(std::ceil(options.seconds * options.rate - 1e-9));
  const double frame = 1.0 / options.rate;
  const long particles = sim.model(cloth).particle_count();
  std::printf("drape run: %d x %d cloth (%ld particles), %s, %s, %d thread(s)\n", options.size, options.size, particles,
              options.method.c_str(), options.material.c_str(), options.threads);
  std::printf("stable-step estimate %.3e s (omega_max %.1f rad/s)\n", sim.stability(cloth).stable_dt,
              sim.stability(cloth).omega_max);
  const auto start = std::chrono::steady_clock::now();
  long steps = 0;
  for (int f = 0; f < frames; ++f) {
    const FrameReport report = sim.advance(frame);
    steps += report.substeps;
    if (!report.diverged.empty()) {
      std::printf("diverged at t = %.4f s: %s\n", sim.health(cloth).time, sim.health(cloth).reason.c_str());
      return 2;
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const Energy e = sim.energy(cloth);
  const double particle_steps = static_cast<double>(steps) * static_cast<double>(particles);
  std::printf("simulated %.3f s in %ld steps (dt %.3e s), wall time %.3f s, %.2fx real time\n", sim.time(), steps,
              steps > 0 ? sim.time() / static_cast<double>(steps) : 0.0, wall, wall > 0.0 ? sim.time() / wall : 0.0);
  std::printf("%.1f ns per particle-step\n", steps > 0 ? wall * 1e9 / particle_steps : 0.0);
  std::printf("energy: kinetic %.6e J, elastic %.6e J, gravity %.6e J, total %.6e J\n", e.kinetic, e.elastic, e.gravity,
              e.total());
  std::printf("max structural strain %.4f %%\n", 100.0 * sim.max_strain(cloth));
  return 0;
}

}  // namespace drape
