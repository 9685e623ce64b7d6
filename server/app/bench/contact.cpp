// The contact suite: that a cloth never passes through itself or another cloth, counted exactly
// every frame, and what contact handling costs.
//
// Each scene (a shipped scene file, its cloths resized to n x n) is run twice on one thread in
// frames of 1/60 s with its own integrator and auto substeps: once as Drape runs it, with
// self-collision and contact between cloths on, and once with both off. The first run's every
// frame is checked with the exact intersection count (check_intersections: CGAL's exact
// predicates) and the smallest distance between features that share no particle over their
// thickness; the check is not timed. The second run shows what contact prevents (its
// intersecting pairs at the end) and gives the cost without it: the overhead is the difference
// of the two runs' stepping times, per frame and per particle-step (the two runs do not follow
// the same motion once contact acts, so it is the cost of the scene with and without contact,
// not of the same steps).
//
// The tunnelling sweep throws a small cloth (0.1 m, 6 x 6) flat at a pinned one (0.5 m, 16 x 16)
// at relative speeds of 1 to 20 m/s, both 1 mm thick: at 20 m/s it crosses 20 thicknesses in a
// millisecond, faster than any step samples.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "intersections.hpp"
#include "protocol_schema.hpp"
#include "served_world.hpp"
#include "suites.hpp"

namespace drape::bench {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

constexpr double kFrame = 1.0 / 60.0;  // s
constexpr double kLeastDistanceRatio = 0.5;

// The scene with every cloth n x n (its size in metres kept), and contact on or off.
json sized(json scene, int n, bool contact) {
  for (json& cloth : scene["cloths"]) {
    cloth["nx"] = cloth["ny"] = n;
    cloth["self_collision"] = contact;
  }
  scene["cloth_contact"]["enabled"] = contact;
  scene["sleep"] = false;  // every frame is stepped, so both runs time the same frames
  return scene;
}

struct Run {
  double stepping_s = 0.0;  // wall time in advance()
  double particle_steps = 0.0;
  long most_intersecting = 0;  // over the frames checked
  double min_distance_ratio = std::numeric_limits<double>::infinity();
  ContactStats contact;  // summed over the cloths
  bool diverged = false;
};

// Runs `frames` frames of the scene; checks every frame when check_every_frame, else the last.
// Steps `frames` frames of the simulation, timing advance() only; checks every frame when
// check_every_frame, else the last; sums the cloths' contact counts (which are per frame).
Run run_frames(Simulation& sim, int frames, bool check_every_frame) {
  Run run;
  sim.reset_counters();
  for (int f = 0; f < frames; ++f) {
    const auto start = Clock::now();
    sim.advance(kFrame);
    run.stepping_s += std::chrono::duration<double>(Clock::now() - start).count();
    for (ClothId id : sim.cloth_ids()) {
      const ContactStats& s = sim.contact_stats(id);
      run.contact.candidates += s.candidates;
      run.contact.contacts += s.contacts;
      run.contact.fallbacks += s.fallbacks;
      run.contact.failures += s.failures;
    }
    if (check_every_frame || f + 1 == frames) {
      const IntersectionReport r = check_intersections(surfaces_of(sim));
      run.most_intersecting = std::max(run.most_intersecting, r.intersecting_pairs);
      run.min_distance_ratio = std::min(run.min_distance_ratio, r.min_distance_ratio);
    }
  }
  for (ClothId id : sim.cloth_ids()) run.diverged = run.diverged || sim.health(id).divergence_count > 0;
  // Particle-steps: each cloth's steps times its particles (the counters sum steps over cloths,
  // which for the scenes here all have the same size).
  const long particles = sim.cloth_ids().empty() ? 0 : sim.model(sim.cloth_ids().front()).particle_count();
  run.particle_steps = static_cast<double>(sim.counters().steps) * static_cast<double>(particles);
  return run;
}

Run run_scene(const json& scene, int frames, bool check_every_frame) {
  ServedWorld world(WorldLimits{});
  if (protocol::check_object(scene, protocol::scene_def()) || world.load_scene(scene)) {
    Run failed;
    failed.diverged = true;  // reported as a failed check
    return failed;
  }
  return run_frames(world.simulation(), frames, check_every_frame);
}

struct SceneCase {
  std::string scene;
  std::vector<int> sizes;
  double seconds;  // simulated
};

// A small cloth thrown flat at a pinned one at `speed` m/s; every frame checked.
Run tunnel(double speed) {
  Simulation sim;
  sim.set_sleep(SleepSettings{false});
  ClothSpec target;
  target.nx = target.ny = 16;
  target.width = target.height = 0.5;
  target.origin = {-0.25, 0.0, 0.25};
  target.u_axis = {1.0, 0.0, 0.0};
  target.v_axis = {0.0, 0.0, -1.0};
  target.thickness = 1e-3;
  target.pins = PinPreset::none;
  const ClothId pinned = sim.add_cloth(target);
  std::vector<int> all(sim.model(pinned).particle_count());
  std::iota(all.begin(), all.end(), 0);
  sim.pin_at_rest(pinned, all);
  ClothSpec body = target;
  body.nx = body.ny = 6;
  body.width = body.height = 0.1;
  body.origin = {-0.037, 0.05, 0.043};  // off the target's lattice lines
  const ClothId thrown = sim.add_cloth(body);
  Field3 v = Field3::Zero(sim.model(thrown).particle_count(), 3);
  v.col(1).setConstant(-speed);
  sim.set_state(thrown, sim.positions(thrown), v);
  Run run = run_frames(sim, 30, true);
  // Below the target: the thrown cloth went through without an intersection being seen.
  if (sim.positions(thrown).col(1).minCoeff() < 0.0) run.most_intersecting = std::max(run.most_intersecting, 1L);
  return run;
}

}  // namespace

SuiteResult contact_suite(const BenchOptions& o) {
  SuiteResult result;
  // twist: its whole turn, two turns of each edge in 4 s, and a little more (quick: the first
  // one and a half turns of each edge). No hanging cloth of 256²: at the default 1 g a particle
  // it weighs 65 kg and tears at its pinned corners (strain 10 at 0.23 s) with or without
  // contact.
  const std::vector<SceneCase> cases =
      o.quick ? std::vector<SceneCase>{{"hanging", {24}, 0.5},
                                       {"fold", {24}, 1.0},
                                       {"stack", {12}, 1.5},
                                       {"twist", {12}, 1.5},
                                       {"spin", {16}, 1.0}}
              : std::vector<SceneCase>{{"hanging", {64, 128}, 1.0},
                                       {"fold", {64, 128}, 2.0},
                                       {"stack", {32, 64}, 2.0},
                                       {"twist", {64, 128}, 4.2},
                                       {"spin", {40, 80}, 2.0}};
  Table table("contact",
              "contact: self-collision and contact between cloths on and off (1 thread, 1/60 s frames, the scene's "
              "method, auto step); intersecting pairs and distances exact, every frame of the run with contact",
              {{"scene"},
               {"n"},
               {"particles"},
               {"frames"},
               {"intersecting_pairs_max"},
               {"min_distance_over_thickness", 3},
               {"contacts_per_frame", 3},
               {"fallbacks"},
               {"failures"},
               {"intersecting_pairs_without_contact"},
               {"ms_per_frame_on", 3},
               {"ms_per_frame_off", 3},
               {"overhead_percent", 3},
               {"overhead_ns_per_particle_step", 3}});
  Plot cost("contact_cost", "contact: time per frame with contact on (solid) and off (dashed)", "particles",
            "ms per frame");
  bool all_clean = true;
  const auto chosen = [&o](const std::string& scene) {
    return o.scenes.empty() || std::find(o.scenes.begin(), o.scenes.end(), scene) != o.scenes.end();
  };
  for (const SceneCase& c : cases) {
    if (!chosen(c.scene)) continue;
    Series on(c.scene + " on"), off(c.scene + " off", true, true);
    on.colour = off.colour = static_cast<int>(&c - cases.data());
    for (int n : o.sizes.empty() ? c.sizes : o.sizes) {
      progress(o, "contact: %s, %d x %d", c.scene.c_str(), n, n);
      json scene = c.scene == "hanging" ? json{{"name", "hanging"},
                                               {"cloths", json::array({{{"nx", n}, {"ny", n}, {"pins", "top_corners"}}})}}
                                        : read_scene(c.scene);
      const int frames = static_cast<int>(std::lround(c.seconds / kFrame));
      const Run with = run_scene(sized(scene, n, true), frames, true);
      const Run without = run_scene(sized(scene, n, false), frames, false);
      const long particles = static_cast<long>(scene["cloths"].size()) * n * n;
      const double ms_on = 1e3 * with.stepping_s / frames, ms_off = 1e3 * without.stepping_s / frames;
      const double overhead_ns = 1e9 * (with.stepping_s - without.stepping_s) / with.particle_steps;
      table.add({c.scene, static_cast<long>(n), particles, static_cast<long>(frames), with.most_intersecting,
                 with.min_distance_ratio, static_cast<double>(with.contact.contacts) / frames,
                 static_cast<long>(with.contact.fallbacks), static_cast<long>(with.contact.failures),
                 without.most_intersecting, ms_on, ms_off, 100.0 * (ms_on / ms_off - 1.0), overhead_ns});
      on.x.push_back(static_cast<double>(particles));
      on.y.push_back(ms_on);
      off.x.push_back(static_cast<double>(particles));
      off.y.push_back(ms_off);
      const std::string name = c.scene + " " + std::to_string(n) + "x" + std::to_string(n);
      result.figures["overhead_percent"][name] = 100.0 * (ms_on / ms_off - 1.0);
      result.figures["intersecting_pairs_max"][name] = with.most_intersecting;
      const bool clean = with.most_intersecting == 0 && !with.diverged && with.contact.failures == 0;
      all_clean = all_clean && clean;
      result.check(name + ": no intersection in any frame", clean,
                   std::to_string(with.most_intersecting) + " intersecting pairs at most, " +
                       std::to_string(with.contact.failures) + " failures" + (with.diverged ? ", diverged" : ""));
      result.figures["min_distance_over_thickness"][name] = with.min_distance_ratio;
      result.check(name + ": distance at least half the thickness", with.min_distance_ratio >= kLeastDistanceRatio,
                   "smallest distance " + format_number(with.min_distance_ratio, 3) + " thickness (at least " +
                       format_number(kLeastDistanceRatio, 2) + ")");
    }
    cost.series.push_back(std::move(on));
    cost.series.push_back(std::move(off));
  }
  result.tables.push_back(std::move(table));
  result.plots.push_back(std::move(cost));

  Table sweep("contact_tunnelling",
              "contact: a 0.1 m cloth thrown flat at a pinned 0.5 m cloth, both 1 mm thick (RK4, auto step, "
              "30 frames each checked exactly)",
              {{"speed_m_per_s", 3},
               {"intersecting_pairs_max"},
               {"min_distance_over_thickness", 3},
               {"contacts"},
               {"fallbacks"},
               {"failures"}});
  Plot closest("contact_tunnelling", "contact: smallest distance over thickness against impact speed", "speed, m/s",
               "smallest distance / thickness");
  closest.log_x = closest.log_y = false;
  Series distances("1 mm thick, 16x16 pinned target", true);
  const std::vector<double> speeds = !chosen("tunnelling") ? std::vector<double>{}
                                     : o.quick ? std::vector<double>{1.0, 5.0, 10.0, 20.0}
                                               : std::vector<double>{1, 2, 3, 5, 7, 10, 14, 20};
  for (double speed : speeds) {
    progress(o, "contact: tunnelling at %.0f m/s", speed);
    const Run r = tunnel(speed);
    sweep.add({speed, r.most_intersecting, r.min_distance_ratio, static_cast<long>(r.contact.contacts),
               static_cast<long>(r.contact.fallbacks), static_cast<long>(r.contact.failures)});
    distances.x.push_back(speed);
    distances.y.push_back(r.min_distance_ratio);
    const std::string name = "tunnelling at " + format_number(speed, 3) + " m/s";
    result.check(name + ": not through, no intersection", r.most_intersecting == 0 && r.contact.failures == 0,
                 std::to_string(r.most_intersecting) + " intersecting pairs at most");
    result.check(name + ": distance at least half the thickness", r.min_distance_ratio >= kLeastDistanceRatio,
                 "smallest distance " + format_number(r.min_distance_ratio, 3) + " thickness");
    result.figures["tunnelling_min_distance_ratio"][format_number(speed, 3)] = r.min_distance_ratio;
  }
  closest.series.push_back(std::move(distances));
  result.tables.push_back(std::move(sweep));
  result.plots.push_back(std::move(closest));
  result.figures["no_intersections"] = all_clean;
  return result;
}

}  // namespace drape::bench
