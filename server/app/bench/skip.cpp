// The skip suite: what not doing the work a scene does not need saves, and what it costs in
// accuracy (nothing, except for sleeping and contact intervals).
//
// Each case is one scene run twice on one thread, frames of 1/60 s in auto-substep mode (RK4):
// with every skip on (as Drape runs), and with one skip off (Skips, SleepSettings, or the
// server's frame encoding). Both runs start from one state, after one warm-up frame; frames are
// timed in batches, restoring that state between batches outside the timed region, so both
// measure the same motion. The work the skip avoids is read from the core's counters (or
// counted, for the encoding), per frame. The results are then compared after the same frames
// from the same start: the skips of Skips must change no bit, except contact intervals, whose
// layers at rest must stay within kSleepTolerance of those resolved after every step, as a
// cloth asleep must of the same cloth kept awake (the encoding never touches the simulation).

#include <chrono>
#include <cmath>
#include <functional>
#include <memory>
#include <numeric>
#include <string>

#include "drape/core/scenes.hpp"
#include "drape/core/simulation.hpp"
#include "frame_codec.hpp"
#include "protocol_schema.hpp"
#include "suites.hpp"

namespace drape::bench {
namespace {

using Clock = std::chrono::steady_clock;

constexpr double kFrame = 1.0 / 60.0;     // s
constexpr double kSleepTolerance = 1e-3;  // m, how far a sleeping cloth may be from an awake one
constexpr int kBatch = 8;                 // frames timed between restores
constexpr int kCompareFrames = 30;        // frames after which the two runs' results are compared

// One scene, and one skip turned off in it.
struct Case {
  std::string scene;
  std::string skip;
  std::string work;  // what the skip avoids, per frame
  std::function<void(Simulation&)> build;
  std::function<void(Simulation&)> disable;  // turns the skip off
  // The work count of one frame, from the counters the frame just left (and the frame's own
  // extra work, see frame).
  std::function<double(const WorkCounters&, double extra)> work_of;
  // One frame; returns the extra work not in the counters (0 unless the case counts its own).
  std::function<double(Simulation&, bool skipping)> frame = [](Simulation& sim, bool) {
    sim.advance(kFrame);
    return 0.0;
  };
  // What the skip may change: nothing (to the bit), the motion within kSleepTolerance, or (the
  // encoding, which never touches the simulation) nothing to compare.
  enum class Effect { none, within_tolerance, not_on_the_simulation };
  Effect effect = Effect::none;
};

// The largest |x_a - x_b| of any particle of any cloth, m.
double max_difference(const Simulation& a, const Simulation& b) {
  double worst = 0.0;
  for (ClothId id : a.cloth_ids()) worst = std::max(worst, (a.positions(id) - b.positions(id)).abs().maxCoeff());
  return worst;
}

struct Run {
  double ms_per_frame = 0.0;
  double work_per_frame = 0.0;
};

Run time_frames(const Case& c, Simulation& sim, bool skipping, double seconds) {
  const auto start_state = sim.snapshot();
  Run run;
  double timed = 0.0, work = 0.0;
  int frames = 0;
  const auto begin = Clock::now();  // the restores count towards `seconds` too
  while (frames == 0 || std::chrono::duration<double>(Clock::now() - begin).count() < seconds) {
    sim.restore(*start_state);
    c.frame(sim, skipping);  // rebuilds the caches restore() dropped, untimed
    sim.reset_counters();
    double extra = 0.0;
    const auto start = Clock::now();
    for (int f = 0; f < kBatch; ++f) extra += c.frame(sim, skipping);
    timed += std::chrono::duration<double>(Clock::now() - start).count();
    work += c.work_of(sim.counters(), extra);
    frames += kBatch;
  }
  sim.restore(*start_state);
  run.ms_per_frame = 1e3 * timed / frames;
  run.work_per_frame = work / frames;
  return run;
}

// A cloth of n x n that hangs from its top corners (scenes::hanging_cloth), sleep off.
std::function<void(Simulation&)> hanging(int n, std::function<void(ClothSpec&)> change = {}) {
  return [n, change](Simulation& sim) {
    sim.set_sleep(SleepSettings{false});
    ClothSpec spec = scenes::hanging_cloth(n);
    if (change) change(spec);
    sim.add_cloth(spec);
  };
}

std::function<void(Simulation&)> disable_skip(bool Skips::*which) {
  return [which](Simulation& sim) {
    Skips skips;
    skips.*which = false;
    sim.set_skips(skips);
  };
}

std::vector<Case> cases(int n) {
  std::vector<Case> all;
  const auto wind_passes = [](const WorkCounters& w, double) { return static_cast<double>(w.wind_evaluations); };
  all.push_back({"no wind, damped springs", "inactive force terms", "wind passes", hanging(n),
                 disable_skip(&Skips::inactive_terms), wind_passes});
  all.push_back({"no wind, undamped springs", "inactive force terms", "wind passes",
                 hanging(n,
                         [](ClothSpec& spec) {
                           spec.material.structural.damping = spec.material.shear.damping = 0.0;
                           spec.material.flex.damping = 0.0;
                         }),
                 disable_skip(&Skips::inactive_terms), wind_passes});

  // Eight obstacles of every shape around the room, none within a metre of the cloth.
  const auto far_obstacles = [n](Simulation& sim) {
    hanging(n)(sim);
    for (int k = 0; k < 8; ++k) {
      Obstacle o;
      const double angle = 2.0 * M_PI * k / 8.0;
      o.shape = k % 4 == 3 ? ObstacleShape::plane : k % 2 == 0 ? ObstacleShape::sphere : ObstacleShape::box;
      o.center = Vec3(3.0 * std::cos(angle), 0.5, 3.0 * std::sin(angle));
      if (o.shape == ObstacleShape::plane) {  // a wall facing the cloth, 3 m away
        o.normal = -o.center.normalized();
      }
      sim.add_obstacle(o);
    }
  };
  all.push_back({"8 obstacles far from the cloth", "obstacle culling", "particle-obstacle tests", far_obstacles,
                 disable_skip(&Skips::obstacle_culling),
                 [](const WorkCounters& w, double) { return static_cast<double>(w.collision_tests); }});

  // Contact between cloth surfaces: a hanging cloth never folds onto itself, and two cloths a
  // metre apart never meet; the work is every box test of contact's broad and narrow phases.
  const auto contact_tests = [](const WorkCounters& w, double) {
    return static_cast<double>(w.contact_node_tests + w.contact_tests);
  };
  all.push_back({"hanging cloth, self-collision on", "flat patches", "contact box tests", hanging(n),
                 disable_skip(&Skips::flat_patches), contact_tests});
  const auto two_apart = [n](Simulation& sim) {
    hanging(n / 2)(sim);
    ClothSpec spec = scenes::hanging_cloth(n / 2);
    spec.origin.x() += 2.0;  // 1 m of air between the two
    sim.add_cloth(spec);
  };
  all.push_back({"two cloths 1 m apart", "distant cloths", "contact box tests", two_apart,
                 disable_skip(&Skips::distant_cloths), contact_tests});

  // A cloth falling flat onto another that lies on a floor, from 0.25 m: until it lands (the
  // timed frames) a contact pass every few steps with contact intervals, one per step without;
  // once they touch, both pass after every step (the comparison, after landing, differs by where
  // the approach's passes fell).
  const auto falling = [n](Simulation& sim) {
    sim.set_sleep(SleepSettings{false});
    Obstacle floor;
    floor.shape = ObstacleShape::plane;
    floor.center = Vec3::Zero();
    floor.normal = Vec3::UnitY();
    sim.add_obstacle(floor);
    for (int layer = 0; layer < 2; ++layer) {
      ClothSpec spec = scenes::hanging_cloth(n / 2);
      spec.pins = PinPreset::none;
      spec.thickness = 4e-3;
      spec.u_axis = Vec3::UnitX();
      spec.v_axis = -Vec3::UnitZ();
      spec.origin = Vec3(-0.5, 1e-3 + 0.25 * layer, 0.5);
      sim.add_cloth(spec);
    }
  };
  Case approach{"a cloth falling onto another", "contact intervals", "contact passes", falling,
                disable_skip(&Skips::contact_intervals),
                [](const WorkCounters& w, double) { return static_cast<double>(w.contact_passes); }};
  approach.effect = Case::Effect::within_tolerance;
  all.push_back(approach);

  const auto particle_updates = [](const WorkCounters& w, double) { return static_cast<double>(w.integrated_particles); };
  all.push_back({"top edge pinned", "pinned particles", "particle updates",
                 hanging(n, [](ClothSpec& spec) { spec.pins = PinPreset::top_edge; }),
                 disable_skip(&Skips::pinned_particles), particle_updates});
  const auto half_pinned = [n](Simulation& sim) {
    hanging(n, [](ClothSpec& spec) { spec.pins = PinPreset::top_edge; })(sim);
    const ClothId id = sim.cloth_ids().front();
    std::vector<int> upper_half(n * n / 2);
    std::iota(upper_half.begin(), upper_half.end(), n * n / 2);
    sim.pin_at_rest(id, upper_half);  // the upper half held
  };
  all.push_back({"upper half pinned", "pinned particles", "particle updates", half_pinned,
                 disable_skip(&Skips::pinned_particles), particle_updates});

  // A damped cloth hanging from its top edge, run until it falls asleep (at most 30 s).
  const auto settled = [n](Simulation& sim) {
    ClothSpec spec = scenes::hanging_cloth(n);
    spec.pins = PinPreset::top_edge;
    spec.forces.damping = 0.02;
    const ClothId id = sim.add_cloth(spec);
    for (int f = 0; f < 30 * 60 && !sim.asleep(id); ++f) sim.advance(kFrame);
  };
  Case rest{"at rest", "sleeping", "cloth steps", settled, [](Simulation& sim) { sim.set_sleep(SleepSettings{false}); },
            [](const WorkCounters& w, double) { return static_cast<double>(w.steps); }};
  rest.effect = Case::Effect::within_tolerance;
  all.push_back(std::move(rest));

  // What the simulation thread of drape serve does for each cloth per frame when a client wants
  // frames in both encodings, and does not do when no client is connected.
  Case clients{"no client connected", "frame encoding", "bytes encoded", hanging(n), [](Simulation&) {},
               [](const WorkCounters&, double extra) { return extra; }};
  clients.effect = Case::Effect::not_on_the_simulation;
  clients.frame = [buffer = std::make_shared<std::string>()](Simulation& sim, bool skipping) {
    sim.advance(kFrame);
    if (skipping) return 0.0;
    double bytes = 0.0;
    for (ClothId id : sim.cloth_ids()) {
      for (protocol::Encoding encoding : {protocol::Encoding::f32, protocol::Encoding::q16}) {
        protocol::FrameHeader header;
        header.version = protocol::kVersion;
        header.encoding = encoding;
        header.cloth = static_cast<std::uint32_t>(id);
        header.time = sim.time();
        protocol::encode_frame(header, sim.positions(id), *buffer);
        bytes += static_cast<double>(buffer->size());
      }
    }
    return bytes;
  };
  all.push_back(std::move(clients));
  return all;
}

}  // namespace

SuiteResult skip_suite(const BenchOptions& o) {
  SuiteResult result;
  const int n = o.quick ? 64 : 128;
  const double seconds = o.quick ? 0.2 : 1.0;  // timed per run
  Table table("skip",
              "skip: time per frame (1/60 s, RK4, auto step, 1 thread) with each skip on and off, " +
                  std::to_string(n) + " x " + std::to_string(n) + " particles",
              {{"scene"},
               {"skip"},
               {"work"},
               {"work_skipped"},
               {"work_not_skipped"},
               {"ms_per_frame_skipped", 3},
               {"ms_per_frame_not_skipped", 3},
               {"saving_percent", 3},
               {"max_difference_m", 3}});
  const std::vector<Case> all = cases(n);
  int done = 0;
  for (const Case& c : all) {
    progress(o, "skip: %s, %s (%d/%zu)", c.scene.c_str(), c.skip.c_str(), ++done, all.size());
    Simulation skipping, working;
    for (Simulation* sim : {&skipping, &working}) {
      c.build(*sim);
      if (sim == &working) c.disable(*sim);
      c.frame(*sim, sim == &skipping);  // warm-up
    }
    const Run on = time_frames(c, skipping, true, seconds);
    const Run off = time_frames(c, working, false, seconds);
    for (int f = 0; f < kCompareFrames; ++f) {
      c.frame(skipping, true);
      c.frame(working, false);
    }
    const double difference =
        c.effect == Case::Effect::not_on_the_simulation ? NAN : max_difference(skipping, working);
    const double saving = 100.0 * (1.0 - on.ms_per_frame / off.ms_per_frame);
    table.add({c.scene, c.skip, c.work, on.work_per_frame, off.work_per_frame, on.ms_per_frame, off.ms_per_frame,
               saving, difference});
    result.figures["saving_percent"][c.scene] = saving;
    const std::string name = c.skip + " (" + c.scene + ")";
    result.check(name + ": less work", on.work_per_frame < off.work_per_frame,
                 format_number(on.work_per_frame, 4) + " " + c.work + " per frame against " +
                     format_number(off.work_per_frame, 4));
    const std::string after = "largest difference after " + std::to_string(kCompareFrames) + " frames: ";
    if (c.effect == Case::Effect::none) {
      result.check(name + ": same result", difference == 0.0, after + format_number(difference, 3) + " m (must be 0)");
    } else if (c.effect == Case::Effect::within_tolerance) {
      result.check(name + ": within tolerance", difference <= kSleepTolerance,
                   after + format_number(difference, 3) + " m (at most " + format_number(kSleepTolerance, 3) + " m)");
    }
  }
  result.tables.push_back(std::move(table));
  return result;
}

}  // namespace drape::bench
