// The stability suite's random stress run: many random scenes (sizes, per-spring materials and
// masses, fabrics that buckle or not, pins, wind, obstacles, moving obstacles, grabs, and large
// parameter jumps in mid-run) in auto-substep mode, with every method but explicit Euler
// (unstable for undamped springs: no step makes it safe), the implicit ones error-controlled
// with steps of at most a frame (like dopri5, at a random tolerance). The core must detect no
// divergence (the auto step keeps every method stable; the midpoint rule's scenes are tallied
// apart, and each divergence must be recovered), and an independent check after every frame
// (non-finite values, speed, strain) must find none the core missed.

#include "stability_stress.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "drape/core/simulation.hpp"

namespace drape::bench {
namespace {

constexpr double kFrame = 1.0 / 60.0;  // s

double log_uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::exp(std::uniform_real_distribution<double>(std::log(lo), std::log(hi))(rng));
}

// A random fabric for a cloth of spec's size and lattice: light to heavy, limp to stiff, of
// any shear, its stretch strong enough to hold its weight over its size with 25 % strain and to
// exceed the shear springs' larger share 1.5 times (validate), viscously damped with a relaxation time
// from 1 us to 1 ms or not at all, and mostly buckling. Its stiffnesses are held to those that
// keep the lattice's highest frequency within the per-spring scenes' (k / m <= 1e9 s^-2, k about
// C for stretch and 16 B / s^2 for bending, m = rho s^2), so that its frames take as many steps.
Fabric random_fabric(std::mt19937_64& rng, const ClothSpec& spec) {
  auto pick = [&](int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng); };
  constexpr double g = 9.8;                                                        // m/s^2
  const double su = spec.width / (spec.nx - 1), sv = spec.height / (spec.ny - 1);  // m
  Fabric f;
  f.density = log_uniform(rng, 0.02, 0.5);
  const double s2 = su * sv;                                                             // m^2
  const double most_stiffness = 1e9 * f.density * s2 * s2 / std::max(su * su, sv * sv);  // N/m, k / m <= 1e9
  const double most_bending = most_stiffness * std::min(su * su, sv * sv) / 16.0;        // N*m
  f.shear = log_uniform(rng, 1.0, std::clamp(most_stiffness / 10.0, 2.0, 1e3));
  // Both stretches exceed both shear shares: the one stretch damping, tau min(C_uu, C_vv), then
  // exceeds the shear damping's share in each direction too.
  const double share = std::max(su * su / (sv * sv), sv * sv / (su * su));
  const double least = std::max(4.0 * f.density * g * std::max(spec.width, spec.height), 1.5 * f.shear * share);  // N/m
  f.stretch_u = log_uniform(rng, least, std::max(std::min(1e5, most_stiffness), 2.0 * least));
  f.stretch_v = log_uniform(rng, least, std::max(std::min(1e5, most_stiffness), 2.0 * least));
  f.bending_u = log_uniform(rng, 1e-7, std::max(std::min(1e-3, most_bending), 2e-7));
  f.bending_v = log_uniform(rng, 1e-7, std::max(std::min(1e-3, most_bending), 2e-7));
  const double relaxation = pick(4) == 0 ? 0.0 : log_uniform(rng, 1e-6, 1e-3);  // s
  f.stretch_damping = relaxation * std::min(f.stretch_u, f.stretch_v);
  f.shear_damping = relaxation * f.shear;
  f.bending_damping = pick(2) == 0 ? 0.0 : relaxation * std::min(f.bending_u, f.bending_v);
  f.buckling = pick(4) != 0;
  return f;
}

// One random scene of the stress run, built from `rng`, physically valid: the static stretch of
// a cloth under its weight, and under the wind's push, stays near 25 % (a softer or heavier
// cloth stretches past the strain limit of a healthy cloth without any numerical fault), and no
// obstacle starts inside a cloth (the projection would then fling particles out through
// springs stretched by the whole overlap in one step).
void build_stress_scene(std::mt19937_64& rng, Simulation& sim) {
  auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  auto pick = [&](int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng); };
  ClothContact apart;  // contact between the cloths, like their self-contact, is not this suite's matter
  apart.enabled = false;
  sim.set_cloth_contact(apart);
  constexpr double g = 9.8;  // m/s^2
  const int cloths = 1 + pick(2);
  for (int c = 0; c < cloths; ++c) {
    ClothSpec spec;
    spec.nx = 3 + pick(14);
    spec.ny = 3 + pick(14);
    spec.width = uniform(0.3, 2.0);
    spec.height = uniform(0.3, 2.0);
    spec.origin = Vec3(uniform(-1, 0) + 2.5 * c, uniform(0, 1.5), uniform(-0.5, 0.5));
    spec.u_axis = Vec3(1, 0, uniform(-0.5, 0.5)).normalized();
    spec.v_axis = pick(2) ? Vec3(0, 1, 0) : Vec3(0, 0, -1);
    const double spacing = std::min(spec.width / (spec.nx - 1), spec.height / (spec.ny - 1));  // m
    double stretch_stiffness = 0.0;  // N/m, of a structural spring (about, for a fabric)
    if (pick(3) == 0) {
      spec.fabric = random_fabric(rng, spec);
      stretch_stiffness = std::min(spec.fabric->stretch_u, spec.fabric->stretch_v);
    } else {
      spec.particle_mass = log_uniform(rng, 1e-4, 1e-1);
      // The top row holds up the others: ny m g <= 0.25 k spacing.
      const double k_least = 4.0 * spec.ny * spec.particle_mass * g / spacing;
      spec.material.structural.stiffness = log_uniform(rng, std::max(1e1, k_least), std::max(1e5, 2.0 * k_least));
      spec.material.shear.stiffness = log_uniform(rng, 1e1, 1e5);
      spec.material.flex.stiffness = log_uniform(rng, 1e1, 1e5);
      for (SpringCoefficients* s : {&spec.material.structural, &spec.material.shear, &spec.material.flex}) {
        // damping ratio from 0 to 0.5 of critical, sometimes exactly 0
        s->damping = pick(4) == 0 ? 0.0 : uniform(0.0, 0.5) * 2.0 * std::sqrt(s->stiffness * spec.particle_mass);
      }
      stretch_stiffness = spec.material.structural.stiffness;
    }
    spec.forces.damping = pick(2) ? 0.0 : uniform(0.0, 0.02);
    if (const int wind = pick(3); wind > 0) {
      const Vec3 u(uniform(-20, 20), uniform(-5, 5), uniform(-20, 20));  // m/s
      // The push per particle, c |u| (viscous) or c spacing^2 |u| (aerodynamic), is held like
      // the weight: ny times it at most 0.25 k spacing.
      const double push_most = 0.25 * stretch_stiffness * spacing / spec.ny;  // N
      const double c_most = push_most / (u.norm() * (wind == 1 ? 1.0 : spacing * spacing));
      spec.forces.wind = Wind{wind == 1 ? WindModel::viscous : WindModel::aerodynamic, u,
                              std::min(c_most, log_uniform(rng, 1e-4, 1e-1))};
    }
    spec.pins = static_cast<PinPreset>(pick(4));
    spec.self_collision = false;
    if (const std::string why = validate(spec); !why.empty()) throw std::logic_error("stress scene: " + why);
    sim.add_cloth(spec);
  }
  Aabb cloths_box;
  for (ClothId id : sim.cloth_ids()) {
    const Aabb b = sim.cloth_bounds(id);
    cloths_box.lo = cloths_box.lo.cwiseMin(b.lo - Vec3::Constant(0.05));
    cloths_box.hi = cloths_box.hi.cwiseMax(b.hi + Vec3::Constant(0.05));
  }
  for (int k = pick(4); k > 0; --k) {
    Obstacle o;
    o.shape = static_cast<ObstacleShape>(pick(3));
    o.velocity = pick(3) == 0 ? Vec3(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)) : Vec3::Zero();
    o.radius = uniform(0.1, 0.6);
    o.half_extents = Vec3(uniform(0.05, 0.5), uniform(0.05, 0.5), uniform(0.05, 0.5));
    o.rotation = Eigen::AngleAxisd(uniform(0, 3.14), Vec3(uniform(-1, 1), 1, uniform(-1, 1)).normalized()).matrix();
    o.normal = Vec3(uniform(-0.3, 0.3), 1, uniform(-0.3, 0.3)).normalized();
    o.contact.static_friction = uniform(0, 1);
    o.contact.kinetic_friction = uniform(0, o.contact.static_friction);
    o.contact.restitution = uniform(0, 1);
    o.contact.relaxation = uniform(0, 1);
    // A plane goes below every cloth (its bounds are unbounded); a sphere or box anywhere
    // around the cloths that misses them.
    bool placed = false;
    for (int attempt = 0; attempt < 50 && !placed; ++attempt) {
      if (o.shape == ObstacleShape::plane) {
        const Vec3 lowest = cloths_box.lo;  // the plane through it, tilted by at most 0.3 rad
        const double drop = uniform(0.0, 1.0) + o.normal.head<2>().norm() * 3.0;
        o.center = Vec3(0.0, lowest.y() - drop, 0.0);
        placed = true;
      } else {
        o.center = Vec3(uniform(-1.5, 4), uniform(-1.5, 2.5), uniform(-1.5, 1.5));
        placed = !bounds(o).overlaps(cloths_box);
      }
    }
    if (placed) sim.add_obstacle(o);
  }
  Stepping stepping;
  const Method methods[] = {Method::symplectic_euler, Method::velocity_verlet, Method::rk4,
                            Method::dopri5,           Method::backward_euler,  Method::bdf2,
                            Method::implicit_midpoint};
  stepping.method = methods[pick(7)];
  if (is_implicit(stepping.method)) stepping.dt = kFrame;  // their auto step: error-controlled, at most a frame
  stepping.tolerance = log_uniform(rng, 1e-8, 1e-3);
  sim.set_stepping(stepping);
  sim.set_sleep(SleepSettings{pick(2) == 0});
}

// A large change in mid-run: stiffness 10x softer to 100x stiffer, particles (a fabric's
// density) 100x lighter to 10x heavier (the stiff and light directions raise the highest frequency tenfold), a grab
// towards a point up to 0.5 m away, or an obstacle dragged by 5 cm.
void jump(std::mt19937_64& rng, Simulation& sim) {
  auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  const ClothId id = sim.cloth_ids().front();
  switch (std::uniform_int_distribution<int>(0, 3)(rng)) {
    case 0: {
      const double factor = log_uniform(rng, 1e-1, 1e2);
      if (ClothSpec spec = sim.spec(id); spec.fabric) {
        Fabric& f = *spec.fabric;  // every stiffness scaled alike keeps the fabric valid
        for (double* stiffness : {&f.stretch_u, &f.stretch_v, &f.shear, &f.bending_u, &f.bending_v})
          *stiffness = std::min(1e8, *stiffness * factor);
        if (validate(spec).empty()) sim.set_mechanics(id, spec);
        break;
      }
      Material m = sim.spec(id).material;
      for (SpringCoefficients* s : {&m.structural, &m.shear, &m.flex})
        s->stiffness = std::min(1e7, s->stiffness * factor);
      sim.set_material(id, m);
      break;
    }
    case 1: {
      const double factor = log_uniform(rng, 1e-2, 1e1);
      if (ClothSpec spec = sim.spec(id); spec.fabric) {
        spec.fabric->density = std::clamp(spec.fabric->density * factor, 1e-3, 1e2);
        sim.set_mechanics(id, spec);
        break;
      }
      sim.set_particle_mass(id, std::clamp(sim.spec(id).particle_mass * factor, 1e-6, 1.0));
      break;
    }
    case 2: {
      const int particle = std::uniform_int_distribution<int>(0, sim.model(id).particle_count() - 1)(rng);
      const bool pinned = std::any_of(sim.pins(id).begin(), sim.pins(id).end(),
                                      [&](const Pin& p) { return p.particle == particle && !p.grabbed; });
      const Vec3 offset = Vec3(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)).normalized() * uniform(0, 0.5);
      if (!pinned) sim.grab(id, particle, Vec3(sim.positions(id).row(particle).transpose()) + offset);
      break;
    }
    default:
      if (!sim.obstacle_ids().empty()) {
        const ObstacleId obstacle = sim.obstacle_ids().front();
        Obstacle o = sim.obstacle(obstacle);
        o.center += Vec3(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)).normalized() * 0.05;
        sim.update_obstacle(obstacle, o);
      }
      break;
  }
}

// What an independent look at the state finds wrong, or "" (thresholds of HealthLimits' defaults).
std::string blown_up(const Simulation& sim, ClothId id) {
  const Field3& x = sim.positions(id);
  const Field3& v = sim.velocities(id);
  if (!x.allFinite() || !v.allFinite()) return "non-finite state";
  if ((v * v).rowwise().sum().maxCoeff() > 1e6) return "speed above 1e3 m/s";
  if (sim.max_strain(id) > 10.0) return "strain above 10";
  return "";
}

}  // namespace

void stability_stress(const BenchOptions& o, SuiteResult& result) {
  // Each scene in auto-substep mode, and (every tenth) the same scene
  // again as a control, awake and stepped with RK4 at 10 times its stable-step estimate, which
  // must diverge and be caught: zero detections in auto mode mean something only if the
  // detector works.
  const int scenes = o.quick ? 200 : 10000;
  const int frames = 20;
  const double frame = kFrame;
  struct Tally {
    long scenes = 0, frames = 0, steps = 0, detected = 0, recovered = 0, undetected = 0, scenes_detected = 0;
    std::string first_detected, first_undetected;
    int first_quiet = -1;               // the first scene without a detected divergence
  } auto_mode, midpoint_mode, control;  // midpoint_mode: the auto-mode scenes of the midpoint rule
  auto run_scene = [&](int s, bool forced, Tally& given) {
    std::mt19937_64 rng(1000003ull * static_cast<unsigned long long>(s) + 17);
    Simulation sim;
    build_stress_scene(rng, sim);
    Tally& t = !forced && sim.stepping().method == Method::implicit_midpoint ? midpoint_mode : given;
    double frame_length = frame;  // s
    const int jump_frame = std::uniform_int_distribution<int>(3, frames - 3)(rng);
    if (forced) {
      Stepping stepping = sim.stepping();
      stepping.method = Method::rk4;
      sim.set_stepping(stepping);
      double least = INFINITY;
      for (ClothId id : sim.cloth_ids()) least = std::min(least, sim.stability(id).stable_dt);
      stepping.auto_dt = false;
      stepping.dt = 10.0 * least;
      sim.set_stepping(stepping);
      sim.set_sleep(SleepSettings{false});
      // Frames at least a step long, so that every step is the full 10x (a coarse, heavy fabric
      // can have a stable step of more than a tenth of a frame).
      frame_length = std::max(frame, stepping.dt);
    }
    ++t.scenes;
    bool any = false;
    for (int f = 0; f < frames; ++f) {
      if (f == jump_frame && !forced) jump(rng, sim);
      const FrameReport report = sim.advance(frame_length);
      ++t.frames;
      t.steps += report.substeps;
      for (ClothId id : sim.cloth_ids()) {
        const std::string where = "scene " + std::to_string(s) + ", frame " + std::to_string(f) + ": ";
        if (std::find(report.diverged.begin(), report.diverged.end(), id) != report.diverged.end()) {
          ++t.detected;
          any = true;
          if (t.first_detected.empty()) t.first_detected = where + sim.health(id).reason;
          sim.restore_last_good(id);
          if (blown_up(sim, id).empty()) ++t.recovered;
        } else if (const std::string why = blown_up(sim, id); !why.empty()) {
          ++t.undetected;
          if (t.first_undetected.empty()) t.first_undetected = where + why;
        }
      }
    }
    t.scenes_detected += any ? 1 : 0;
    if (!any && t.first_quiet < 0) t.first_quiet = s;
  };
  for (int s = 0; s < scenes; ++s) {
    if (s % 50 == 0) progress(o, "stability: random scenes %d..%d of %d", s + 1, std::min(scenes, s + 50), scenes);
    run_scene(s, false, auto_mode);
    if (s % 10 == 0) run_scene(s, true, control);
  }
  Table stress{"stability_stress",
               "stability: random scenes, 20 frames each (auto: auto-substep mode, one large change in mid-run, "
               "the implicit methods error-controlled, steps of at most a frame, the midpoint rule's scenes on a row "
               "of their own; control: RK4 at 10x the stable-step estimate)",
               {{"mode"},
                {"scenes"},
                {"frames"},
                {"steps"},
                {"scenes_diverged"},
                {"divergences_detected"},
                {"recovered"},
                {"undetected"},
                {"first"}}};
  for (const auto& [mode, t] : {std::pair<std::string, const Tally&>{"auto", auto_mode},
                                {"auto, implicit midpoint", midpoint_mode},
                                {"control", control}})
    stress.add({mode, t.scenes, t.frames, t.steps, t.scenes_detected, t.detected, t.recovered, t.undetected,
                !t.first_undetected.empty() ? t.first_undetected
                                            : (t.first_detected.empty() ? std::string("-") : t.first_detected)});
  result.check("random stress: no divergence in auto-substep mode (every method but the implicit midpoint rule)",
               auto_mode.detected == 0,
               std::to_string(auto_mode.detected) + " detected" +
                   (auto_mode.first_detected.empty() ? "" : " (first: " + auto_mode.first_detected + ")"));
  result.check(
      "random stress: every control scene's divergence detected and recovered",
      control.scenes_detected == control.scenes && control.recovered == control.detected,
      std::to_string(control.scenes_detected) + " of " + std::to_string(control.scenes) + " scenes caught, " +
          std::to_string(control.recovered) + " of " + std::to_string(control.detected) + " recovered" +
          (control.first_quiet < 0 ? "" : " (first missed: scene " + std::to_string(control.first_quiet) + ")"));
  const long undetected = auto_mode.undetected + midpoint_mode.undetected + control.undetected;
  const std::string first_undetected =
      !auto_mode.first_undetected.empty() ? auto_mode.first_undetected : midpoint_mode.first_undetected;
  result.check("random stress: no undetected divergence", undetected == 0,
               std::to_string(undetected) + (first_undetected.empty() ? "" : " (first: " + first_undetected + ")"));
  result.check("random stress: every divergence of the implicit midpoint rule recovered",
               midpoint_mode.recovered == midpoint_mode.detected,
               std::to_string(midpoint_mode.detected) + " detected in " +
                   std::to_string(midpoint_mode.scenes_detected) + " of " + std::to_string(midpoint_mode.scenes) +
                   " scenes, " + std::to_string(midpoint_mode.recovered) + " recovered" +
                   (midpoint_mode.first_detected.empty() ? "" : " (first: " + midpoint_mode.first_detected + ")"));
  result.figures["stress"] = {{"scenes", auto_mode.scenes},
                              {"detected", auto_mode.detected},
                              {"undetected", undetected},
                              {"midpoint_scenes", midpoint_mode.scenes},
                              {"midpoint_detected", midpoint_mode.detected},
                              {"control_scenes", control.scenes},
                              {"control_caught", control.scenes_detected},
                              {"control_recovered", control.recovered},
                              {"control_detected", control.detected}};
  result.tables.push_back(std::move(stress));
}

}  // namespace drape::bench
