#include "run_command.hpp"

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>

#include "frame_codec.hpp"
#include "run_log.hpp"
#include "served_world.hpp"
#include "surface.hpp"
#include "thread_pool.hpp"

namespace drape {
namespace {

using nlohmann::json;

// The default scene: a size x size cloth of 1 m x 1 m hanging from its top corners, not sleeping
// (so that the run measures stepping).
json default_scene(const RunOptions& o) {
  return {
      {"name", "hanging"},
      {"sleep", false},
      {"cloths", json::array({{{"nx", o.size}, {"ny", o.size}, {"material", o.material}, {"pins", "top_corners"}}})}};
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Wavefront OBJ of every cloth: one object each, the vertices of its topology message (every
// particle, or a cut cloth's present ones) with their UVs, and its triangles (1-based indices).
bool write_obj(const std::string& path, const Simulation& sim) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "# Drape cloth shape at t = %.6f s\n", sim.time());
  long base = 1;
  Field3 gathered;
  for (ClothId id : sim.cloth_ids()) {
    const ClothModel& m = sim.model(id);
    const Field3& x = protocol::sent_rows(m, sim.positions(id), gathered);
    std::fprintf(f, "o cloth_%d\n", id);
    for (Eigen::Index k = 0; k < x.rows(); ++k) std::fprintf(f, "v %.9g %.9g %.9g\n", x(k, 0), x(k, 1), x(k, 2));
    for (int p = 0; p < m.particle_count(); ++p) {
      if (!m.present(p)) continue;
      std::fprintf(f, "vt %.6g %.6g\n", m.nx > 1 ? double(p % m.nx) / (m.nx - 1) : 0.0,
                   m.ny > 1 ? double(p / m.nx) / (m.ny - 1) : 0.0);
    }
    const std::vector<int> triangles = protocol::surface_triangles(m);
    for (std::size_t t = 0; t < triangles.size(); t += 3) {
      const long a = base + triangles[t], b = base + triangles[t + 1], c = base + triangles[t + 2];
      std::fprintf(f, "f %ld/%ld %ld/%ld %ld/%ld\n", a, a, b, b, c, c);
    }
    base += x.rows();
  }
  return std::fclose(f) == 0;
}

// Appends one binary frame per cloth to the output stream.
void write_frames(std::ofstream& out, const ServedWorld& world, protocol::Encoding encoding, std::string& buffer) {
  const Simulation& sim = world.simulation();
  Field3 gathered;
  for (ClothId id : sim.cloth_ids()) {
    protocol::FrameHeader header;
    header.version = protocol::kVersion;
    header.encoding = encoding;
    header.frame = world.frame();
    header.cloth = static_cast<std::uint32_t>(id);
    header.time = sim.time();
    header.flags = sim.asleep(id) ? protocol::kFlagAsleep : 0u;
    protocol::encode_frame(header, protocol::sent_rows(sim.model(id), sim.positions(id), gathered), buffer);
    out.write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
  }
}

}  // namespace

void add_run_command(CLI::App& app, RunOptions& options) {
  CLI::App* run = app.add_subcommand("run", "Simulate a scene as fast as possible, without network");
  run->add_option("--scene", options.scene, "Scene file (default: a cloth hanging from its top corners)");
  run->add_option("--seconds", options.seconds, "Simulated time, s")->check(CLI::Range(0.0, 1e6));
  run->add_option("--size", options.size, "Particles per side of the default cloth")->check(CLI::Range(2, 4096));
  run->add_option("--material", options.material, "Material of the default cloth")
      ->check(CLI::IsMember(material_preset_names()));
  std::vector<std::string> methods;
  for (Method m : all_methods()) methods.emplace_back(method_name(m));
  run->add_option("--method", options.method, "Integrator (default: the scene's)")->check(CLI::IsMember(methods));
  run->add_option("--dt", options.dt, "Largest time step, s (default: the scene's)")->check(CLI::Range(1e-9, 1.0));
  run->add_flag("--fixed-dt", options.fixed_dt,
                "Step exactly --dt, not capped by the stable-step estimate (which may diverge)");
  run->add_option("--rate", options.rate, "Frames per simulated second")->check(CLI::Range(1.0, 10000.0));
  run->add_option("--threads", options.threads, "Threads for the force evaluation")->check(CLI::Range(1, 64));
  run->add_option("--out", options.out, "Output: FILE.obj for the final shape, any other name for every frame");
  run->add_option("--encoding", options.encoding, "Encoding of written frames")->check(CLI::IsMember({"f32", "q16"}));
  run->add_flag("--quiet", options.quiet, "No progress lines");
  run->add_flag("--json", options.json, "Print the summary as one JSON object (and nothing else) on stdout");
  CLI::Option* replay = run->add_option("--replay", options.replay,
                                        "Reproduce a run recorded by drape serve --record, checking each frame");
  for (const char* scene_option :
       {"--scene", "--seconds", "--size", "--material", "--method", "--dt", "--fixed-dt", "--rate"})
    replay->excludes(run->get_option(scene_option));  // the log holds the scene and the timing
  run->callback([&options] {
    const int code = options.replay.empty() ? run_simulation(options) : replay_run(options);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

int run_simulation(const RunOptions& o) {
  std::unique_ptr<ThreadPool> pool;  // outlives the world that uses it
  ServedWorld world(WorldLimits{1L << 26, ""});
  std::optional<protocol::ProtocolError> error;
  if (o.scene.empty()) {
    const json scene = default_scene(o);
    error = protocol::check_object(scene, protocol::scene_def());
    if (!error) error = world.load_scene(scene);
  } else {
    error = world.load_scene_file(o.scene);
  }
  if (error) {
    std::fprintf(stderr, "drape run: %s\n", error->message.c_str());
    return 1;
  }
  Simulation& sim = world.simulation();
  Stepping stepping = sim.stepping();
  if (!o.method.empty()) stepping.method = *parse_method(o.method);
  if (o.dt > 0) stepping.dt = o.dt;
  if (o.fixed_dt) stepping.auto_dt = false;
  sim.set_stepping(stepping);
  if (o.threads > 1) {
    pool = std::make_unique<ThreadPool>(o.threads);
    world.set_executor(pool.get());
  }

  std::ofstream frames_out;
  const bool write_obj_file = !o.out.empty() && ends_with(o.out, ".obj");
  const protocol::Encoding encoding = *protocol::parse_encoding(o.encoding);
  std::string buffer;
  if (!o.out.empty() && !write_obj_file) {
    frames_out.open(o.out, std::ios::binary);
    if (!frames_out) {
      std::fprintf(stderr, "drape run: cannot write %s\n", o.out.c_str());
      return 1;
    }
    write_frames(frames_out, world, encoding, buffer);
  }

  const int frames = static_cast<int>(std::ceil(o.seconds * o.rate - 1e-9));
  const double frame = 1.0 / o.rate;
  const long particles = world.present_particle_count();
  if (!o.json) {
    std::printf("drape run: scene \"%s\", %zu cloth(s), %ld particles, %s, %d thread(s), %d frames of %.4g s\n",
                world.scene_name().c_str(), sim.cloth_ids().size(), particles,
                std::string(method_name(stepping.method)).c_str(), o.threads, frames, frame);
    for (ClothId id : sim.cloth_ids()) {
      const StabilityEstimate& estimate = sim.stability(id);
      char limit[64];  // an implicit method has none
      if (std::isfinite(estimate.stable_dt)) {
        std::snprintf(limit, sizeof limit, "%.3e s", estimate.stable_dt);
      } else {
        std::snprintf(limit, sizeof limit, "none (implicit method)");
      }
      std::printf("  cloth %d: %d x %d, stable-step estimate %s (omega_max %.1f rad/s)\n", id, sim.model(id).nx,
                  sim.model(id).ny, limit, estimate.omega_max);
    }
  }
  json summary{{"scene", world.scene_name()},
               {"method", method_name(stepping.method)},
               {"threads", o.threads},
               {"particles", particles},
               {"frames", frames},
               {"diverged", json::array()}};
  const auto start = std::chrono::steady_clock::now();
  auto last_progress = start;
  long particle_steps = 0;
  for (int f = 0; f < frames; ++f) {
    const std::vector<DivergenceReport> diverged = world.advance(frame);
    for (ClothId id : sim.cloth_ids())
      if (!sim.asleep(id))
        particle_steps += static_cast<long>(sim.substeps_for(id, frame)) * sim.model(id).present_count();
    if (!diverged.empty()) {
      for (const DivergenceReport& d : diverged) {
        summary["diverged"].push_back({{"cloth", d.cloth}, {"time", d.time}, {"reason", d.reason}});
        if (!o.json) std::printf("cloth %d diverged at t = %.4f s: %s\n", d.cloth, d.time, d.reason.c_str());
      }
      if (o.json) std::printf("%s\n", summary.dump(2).c_str());
      return 2;
    }
    if (frames_out.is_open()) write_frames(frames_out, world, encoding, buffer);
    const auto now = std::chrono::steady_clock::now();
    if (!o.quiet && now - last_progress > std::chrono::seconds(1)) {
      last_progress = now;
      std::fprintf(stderr, "  %5.1f %%  t = %.3f s  %.1f s wall\n", 100.0 * (f + 1) / frames, sim.time(),
                   std::chrono::duration<double>(now - start).count());
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double ns_per_particle_step = particle_steps > 0 ? wall * 1e9 / static_cast<double>(particle_steps) : 0.0;
  if (!o.json)
    std::printf("simulated %.3f s in %.3f s wall, %.2fx real time, %.1f ns per particle-step\n", sim.time(), wall,
                wall > 0.0 ? sim.time() / wall : 0.0, ns_per_particle_step);
  summary["time"] = sim.time();
  summary["wall"] = wall;
  summary["realtime_factor"] = wall > 0.0 ? sim.time() / wall : 0.0;
  summary["ns_per_particle_step"] = ns_per_particle_step;
  const WorkCounters& work = sim.counters();
  summary["contact"] = {{"box_tests", work.contact_tests},
                        {"candidates", work.contact_candidates},
                        {"contacts", work.contacts},
                        {"fallbacks", work.contact_fallbacks},
                        {"passes", work.contact_passes},
                        {"seconds", work.contact_seconds},
                        {"steps", work.steps}};
  summary["cloths"] = json::array();
  for (ClothId id : sim.cloth_ids()) {
    const Energy e = sim.energy(id);
    if (!o.json)
      std::printf(
          "  cloth %d: energy kinetic %.6e J, elastic %.6e J, gravity %.6e J, total %.6e J; max strain %.4f %%%s\n", id,
          e.kinetic, e.elastic, e.gravity, e.total(), 100.0 * sim.max_strain(id), sim.asleep(id) ? " (asleep)" : "");
    const Aabb box = sim.cloth_bounds(id);  // of its particles (a cut cloth's present ones)
    const Eigen::RowVector3d lo = box.lo.transpose(), hi = box.hi.transpose();
    summary["cloths"].push_back(
        {{"id", id},
         {"nx", sim.model(id).nx},
         {"ny", sim.model(id).ny},
         {"energy", {{"kinetic", e.kinetic}, {"elastic", e.elastic}, {"gravity", e.gravity}, {"total", e.total()}}},
         {"max_strain", sim.max_strain(id)},
         {"asleep", sim.asleep(id)},
         {"stable_dt", sim.stability(id).stable_dt},
         {"bounds", {{"min", {lo(0), lo(1), lo(2)}}, {"max", {hi(0), hi(1), hi(2)}}}}});
  }
  if (write_obj_file && !write_obj(o.out, sim)) {
    std::fprintf(stderr, "drape run: cannot write %s\n", o.out.c_str());
    return 1;
  }
  if (o.json)
    std::printf("%s\n", summary.dump(2).c_str());
  else if (!o.out.empty())
    std::printf("wrote %s\n", o.out.c_str());
  return 0;
}

int replay_run(const RunOptions& o) {
  std::string error;
  const std::optional<RunLog> log = read_run_log(o.replay, error);
  if (!log) {
    std::fprintf(stderr, "drape run: %s\n", error.c_str());
    return 1;
  }
  std::unique_ptr<ThreadPool> pool;  // outlives the world that uses it
  ServedWorld world(WorldLimits{log->max_particles, ""});
  if (auto e = world.load_scene(log->scene, log->scene_name)) {
    std::fprintf(stderr, "drape run: %s: the recorded scene: %s\n", o.replay.c_str(), e->message.c_str());
    return 1;
  }
  if (o.threads > 1) {
    pool = std::make_unique<ThreadPool>(o.threads);
    world.set_executor(pool.get());
  }
  std::ofstream frames_out;
  if (!o.out.empty()) {
    frames_out.open(o.out, std::ios::binary);
    if (!frames_out) {
      std::fprintf(stderr, "drape run: cannot write %s\n", o.out.c_str());
      return 1;
    }
  }
  const protocol::Encoding encoding = *protocol::parse_encoding(o.encoding);
  std::string buffer;
  long frames = 0, commands = 0;
  const auto start = std::chrono::steady_clock::now();
  for (const RunLog::Entry& e : log->entries) {
    auto differs = [&](const std::string& why) {
      std::fprintf(stderr, "drape run: %s:%ld: %s\n", o.replay.c_str(), e.line, why.c_str());
      return 3;
    };
    const std::string at = std::to_string(world.frame());
    switch (e.kind) {
      case RunLog::Entry::Kind::command:
      case RunLog::Entry::Kind::load_scene: {
        if (e.index != world.frame())
          return differs("recorded after frame " + std::to_string(e.index) + ", but the replay is at frame " + at);
        std::optional<protocol::ProtocolError> failed;
        if (e.kind == RunLog::Entry::Kind::load_scene) {
          failed = world.load_scene(e.body, e.scene_name);
        } else {
          const protocol::CheckResult checked = protocol::check_message(e.body.dump());
          if (!checked.command) return differs("not a valid command: " + checked.error.message);
          const Applied applied = world.apply(*checked.command);
          failed = applied.error;
          if (applied.changed) world.mark_all_moved();
        }
        if (failed) return differs("the recorded command fails on replay: " + failed->message);
        ++commands;
        break;
      }
      case RunLog::Entry::Kind::frame: {
        const bool initial = frames == 0 && e.index == world.frame() && !e.advanced;
        if (!initial) {
          if (e.index != world.frame() + 1)
            return differs("frame " + std::to_string(e.index) + " out of sequence (the replay is at frame " + at + ")");
          if (e.advanced && !world.running())
            return differs("frame " + std::to_string(e.index) + " advanced, but the replayed world is paused");
          if (e.advanced)
            world.advance(1.0 / log->rate);  // a divergence pauses it, as it did when recorded
          else
            world.next_frame_index();
        }
        const std::string hash = hash_text(frame_hash(world.simulation()));
        if (hash != e.hash)
          return differs("frame " + std::to_string(e.index) + " differs from the recorded run (hash " + hash +
                         ", recorded " + e.hash + ")");
        if (frames_out.is_open()) write_frames(frames_out, world, encoding, buffer);
        ++frames;
        break;
      }
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf(
      "drape run: replayed %s: %ld frames (to index %u, t = %.6f s) and %ld commands in %.3f s; every frame "
      "matches the recorded run bit for bit\n",
      o.replay.c_str(), frames, world.frame(), world.simulation().time(), commands, wall);
  if (!o.out.empty()) std::printf("wrote %s\n", o.out.c_str());
  return 0;
}

}  // namespace drape
