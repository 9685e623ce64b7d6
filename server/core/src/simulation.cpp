#include "drape/core/simulation.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <limits>

#include "contact.hpp"
#include "measure.hpp"
#include "stepper.hpp"

namespace drape {
namespace {

// The most of the springs' alignment (see Alignment) ever left to the auto step's safety factor.
constexpr double kMostAlignmentTolerance = 1.25;

// Per-band results of the pass that follows every step.
struct BandResult {
  std::uint64_t tests = 0;  // particle-obstacle tests
  std::uint64_t contacts = 0;
  Aabb box;
  double strain = 0.0;  // largest structural strain of the band's rows (per frame)
  detail::SpringLoad load;  // largest spring load of the band's particles (per frame, auto step only)
};

std::string format_reason(const char* what, double value, const char* unit, double limit) {
  char text[160];
  std::snprintf(text, sizeof text, "%s %.3g%s above the limit of %.3g%s", what, value, unit, limit, unit);
  return text;
}

}  // namespace

// The persistent state of one cloth: what a snapshot keeps.
struct ClothData {
  ClothSpec spec;
  ClothModel model;
  Field3 x, v;            // (n x 3) positions (m) and velocities (m/s)
  std::vector<Pin> pins;  // sorted by particle
  ClothHealth health;
  StabilityEstimate stability;
  double stability_strain = 0.0;  // the strain the estimate assumed
  Alignment stability_alignment;  // and the alignment
  detail::SpringLoad rest_load;   // max_spring_load of the rest lattice
  bool asleep = false;
  double calm_time = 0.0;      // s the cloth has been below the sleep speed
  double max_speed = 0.0;      // m/s after the last step
  Aabb sleep_box;              // bounds when it fell asleep
  Field3 good_x, good_v;       // state at the end of the last healthy frame
  std::vector<Pin> good_pins;  // and its pins
  double dopri_h = 0.0;        // s, next dopri5 step to try (0: start from the step cap)
};

struct ClothEntry {
  ClothData data;
  detail::FreeSpans spans;
  detail::Workspace ws;
  std::vector<BandResult> bands;
};

struct Simulation::Snapshot {
  std::map<ClothId, ClothData> cloths;
  std::map<ClothId, Field3> verlet_accel;  // velocity Verlet's carried accelerations, where valid
  std::map<ObstacleId, Obstacle> obstacles;
  ClothId next_cloth = 0;
  ObstacleId next_obstacle = 0;
  double time = 0.0;
  Stepping stepping;
};

struct Simulation::World {
  std::map<ClothId, ClothEntry> cloths;
  std::map<ObstacleId, Obstacle> obstacles;
  ClothId next_cloth = 0;
  ObstacleId next_obstacle = 0;
  double time = 0.0;
  Stepping stepping;
  HealthLimits limits;
  SleepSettings sleep;
  Skips skips;
  WorkCounters counters;
  Executor* executor = nullptr;
  int min_parallel_particles = 1024;
  // The obstacles at the time of the step being finished, and whether their bounds miss the
  // cloth's (capacity reserved).
  std::vector<Obstacle> placed;
  std::vector<char> culled;

  ClothEntry& cloth(ClothId id) {
    auto it = cloths.find(id);
    assert(it != cloths.end() && "unknown cloth id");
    return it->second;
  }
  const ClothEntry& cloth(ClothId id) const {
    auto it = cloths.find(id);
    assert(it != cloths.end() && "unknown cloth id");
    return it->second;
  }

  int bands_for(const ClothModel& m) const {
    if (executor == nullptr || m.particle_count() < min_parallel_particles) return 1;
    return std::max(1, std::min(executor->concurrency(), m.ny / 4));
  }

  // Sizes a cloth's buffers for its lattice, the method and the thread count, and applies the
  // skips, keeping its state, its estimate and its cached accelerations.
  void reallocate(ClothEntry& e) {
    ClothData& d = e.data;
    const int bands = bands_for(d.model);
    e.ws.allocate(d.model.nx, d.model.ny, bands, stepping.method);
    e.bands.assign(bands, BandResult{});
    e.spans.build(d.model.nx, d.model.ny, d.pins, skips.pinned_particles);
    d.model.skip_inactive_terms = skips.inactive_terms;
  }

  // After a change of model, state, pins or method: buffers, a new stable-step estimate, a fresh
  // dopri5 controller, no cached accelerations; wakes the cloth.
  void rebuild(ClothEntry& e) {
    ClothData& d = e.data;
    reallocate(e);
    d.stability_strain = detail::max_structural_strain(d.model, d.x);
    if (!std::isfinite(d.stability_strain)) d.stability_strain = 0.0;
    d.stability_alignment = Alignment{};
    if (stepping.auto_dt) {  // only the auto step follows the springs' alignment (see check_frame)
      d.rest_load = detail::max_spring_load(d.model, detail::rest_lattice(d.model), e.spans);
      d.stability_alignment = alignment(d, detail::max_spring_load(d.model, d.x, e.spans));
    }
    d.stability = estimate_stability(d.model, stepping.method, d.stability_strain, d.stability_alignment);
    d.dopri_h = 0.0;
    e.ws.invalidate();
    wake(e);
  }

  // How far the alignment may grow before the estimate follows it. A step of safety * stable_dt
  // stays stable while a stiffness ratio R raises the frequency by sqrt(R) <= 1 / safety and a
  // damping ratio R raises the damping rate by R <= 1 / safety; half of that margin (in ratio,
  // 1 / safety for stiffness and 1 / sqrt(safety) for damping), at most
  // kMostAlignmentTolerance, is left to it.
  Alignment alignment_tolerance() const {
    const double s = stepping.safety;
    return {std::clamp(1.0 / s, 1.0, kMostAlignmentTolerance), std::clamp(1.0 / std::sqrt(s), 1.0, kMostAlignmentTolerance)};
  }

  // The cloth's spring load in its current shape against its rest lattice's. Ratios within the
  // tolerance count as 1, as do non-finite ones.
  Alignment alignment(const ClothData& d, const detail::SpringLoad& load) const {
    const auto ratio = [](double now, double rest, double tolerance) {
      const double r = now / rest;
      return rest > 0.0 && std::isfinite(r) && r > tolerance ? r : 1.0;
    };
    const Alignment tolerance = alignment_tolerance();
    return {ratio(load.stiffness, d.rest_load.stiffness, tolerance.stiffness),
            ratio(load.damping, d.rest_load.damping, tolerance.damping)};
  }

  static void wake(ClothEntry& e) {
    e.data.asleep = false;
    e.data.calm_time = 0.0;
  }

  void wake_all() {
    for (auto& [id, e] : cloths) wake(e);
  }

  // The largest step the settings allow for this cloth, s.
  double step_cap(const ClothData& d) const {
    if (stepping.auto_dt && d.stability.stable_dt > 0.0)
      return std::min(stepping.dt, stepping.safety * d.stability.stable_dt);
    return stepping.dt;
  }

  int substeps(const ClothData& d, double duration) const {
    if (stepping.substeps > 0) return std::min(stepping.substeps, stepping.max_substeps);
    const double n = std::ceil(duration / step_cap(d) * (1.0 - 1e-12));
    return static_cast<int>(std::clamp(n, 1.0, static_cast<double>(stepping.max_substeps)));
  }

  detail::StepContext context(ClothEntry& e) {
    return {e.data.model, e.data.pins, e.spans, executor, static_cast<int>(e.bands.size()), counters};
  }

  // Grabbed pins chase their targets: velocity = (target - position) / max(time constant, h),
  // at most kMaxGrabSpeed. The particle's velocity follows; the cached accelerations, which saw
  // the old one in its neighbours' damping, are dropped.
  static void steer_grabs(ClothEntry& e, double h) {
    ClothData& d = e.data;
    for (Pin& pin : d.pins) {
      if (!pin.grabbed) continue;
      Vec3 velocity = (pin.target - pin.position) / std::max(kGrabTimeConstant, h);
      const double speed = velocity.norm();
      if (speed > kMaxGrabSpeed) velocity *= kMaxGrabSpeed / speed;
      if (velocity != pin.velocity) e.ws.invalidate();
      pin.velocity = velocity;
      d.v.row(pin.particle) = velocity.transpose().array();
    }
  }
  static void move_pins(ClothData& d, double h) {
    for (Pin& pin : d.pins) pin.position += h * pin.velocity;
  }

  // Collisions against the obstacles (as they are at frame time t_end) and the per-step health
  // check. Returns false if the cloth diverged.
  bool after_step(ClothEntry& e, double h, double t_end) {
    ClothData& d = e.data;
    const int nx = d.model.nx;
    const int ny = d.model.ny;
    const int bands = static_cast<int>(e.bands.size());
    placed.clear();
    culled.clear();
    bool any_touch = false;
    if (!obstacles.empty()) {
      auto bound_rows = [&](int t) {
        const auto [r0, r1] = detail::band_rows(t, bands, ny);
        Aabb box;
        for (int c = 0; c < 3; ++c) {
          const auto col =
              d.x.col(c).segment(static_cast<Eigen::Index>(r0) * nx, static_cast<Eigen::Index>(r1 - r0) * nx);
          box.lo[c] = col.minCoeff();
          box.hi[c] = col.maxCoeff();
        }
        e.bands[t].box = box;
      };
      parallel_for(executor, bands, bound_rows);
      Aabb box = e.bands[0].box;
      for (const BandResult& b : e.bands) {
        box.lo = box.lo.cwiseMin(b.box.lo);
        box.hi = box.hi.cwiseMax(b.box.hi);
      }
      for (const auto& [id, o] : obstacles) {
        Obstacle moved = o;
        moved.center += t_end * o.velocity;
        const bool cull = skips.obstacle_culling && !may_touch(moved, box);
        placed.push_back(moved);
        culled.push_back(cull);
        any_touch = any_touch || !cull;
        if (cull) ++counters.obstacles_culled;
      }
    }
    // Without contacts, the speeds the step noted as it wrote each row are still those of the
    // state; otherwise they are noted here, after the contacts, band by band.
    const bool speeds_noted = e.ws.row_speeds_valid && !any_touch;
    e.ws.row_speeds_valid = false;
    if (!speeds_noted) {
      const detail::MutableFieldView v = detail::mutable_view(d.v);
      auto check_rows = [&](int t) {
        const auto [r0, r1] = detail::band_rows(t, bands, ny);
        BandResult& r = e.bands[t];
        r.tests = 0;
        r.contacts = 0;
        if (any_touch) resolve_contacts(e, h, r0, r1, r);
        for (int j = r0; j < r1; ++j) detail::note_row_speeds(e.spans, nx, v, j, e.ws);
      };
      parallel_for(executor, bands, check_rows);
      std::uint64_t contacts = 0;
      for (const BandResult& r : e.bands) {
        counters.collision_tests += r.tests;
        contacts += r.contacts;
      }
      if (contacts > 0) e.ws.invalidate();  // the cached accelerations no longer match (x, v)
    }
    // The free particles' rows, then the pinned ones at their prescribed velocities.
    double max_speed2 = 0.0;
    bool finite = true;
    for (int j = 0; j < ny; ++j) {
      max_speed2 = std::max(max_speed2, e.ws.row_speed2[j]);
      finite = finite && e.ws.row_finite[j];
    }
    for (const Pin& pin : d.pins) {
      const Vec3& u = pin.velocity;
      max_speed2 = std::max(max_speed2, detail::squared_speed(u.x(), u.y(), u.z()));
      finite = finite && u.allFinite();
    }
    return check_speed(d, max_speed2, finite, t_end);
  }

  // Pushes the free particles of rows [r0, r1) out of the obstacles (`placed`, in id order),
  // counting tests and contacts in r. A culled obstacle cannot hold a particle that is still
  // inside the cloth's box, only one that an earlier contact of this pass has moved: it is
  // tested then, so that culling changes nothing.
  void resolve_contacts(ClothEntry& e, double h, int r0, int r1, BandResult& r) {
    ClothData& d = e.data;
    const int nx = d.model.nx;
    for (int j = r0; j < r1; ++j) {
      e.spans.for_row(j, [&](int i0, int i1) {
        for (int p = j * nx + i0; p < j * nx + i1; ++p) {
          bool moved = false;
          for (std::size_t k = 0; k < placed.size(); ++k) {
            if (culled[k] && !moved) continue;
            const Obstacle& o = placed[k];
            ++r.tests;
            const Vec3 position = d.x.row(p).transpose();
            if (auto hit = penetration(o, position)) {
              Vec3 x = position;
              Vec3 u = d.v.row(p).transpose();
              detail::resolve_contact(o, *hit, e.ws.x_out.row(p).transpose(), h, x, u);
              d.x.row(p) = x.transpose().array();
              d.v.row(p) = u.transpose().array();
              ++r.contacts;
              moved = true;
            }
          }
        }
      });
    }
  }

  // Records the cloth's largest speed after a step; false (a divergence) if it is not finite or
  // above the limit.
  bool check_speed(ClothData& d, double max_speed2, bool finite, double t_end) {
    d.max_speed = std::sqrt(max_speed2);
    if (!finite) return diverge(d, t_end, "non-finite velocity");
    if (d.max_speed > limits.max_speed) {
      return diverge(d, t_end, format_reason("speed", d.max_speed, " m/s", limits.max_speed));
    }
    return true;
  }

  bool diverge(ClothData& d, double t_offset, std::string reason) {
    d.health.diverged = true;
    d.health.time = time + t_offset;
    d.health.reason = std::move(reason);
    ++d.health.divergence_count;
    return false;
  }

  // A cloth whose energy physics conserves: no damping, no wind, no moving pins, no contact.
  bool conserves_energy(const ClothData& d) const {
    const ClothModel& m = d.model;
    if (m.forces.damping > 0.0) return false;
    if (m.forces.wind.model != WindModel::none && m.forces.wind.coefficient > 0.0) return false;
    for (const SpringFamily& f : m.springs) {
      if (f.damping > 0.0) return false;
    }
    for (const Pin& p : d.pins) {
      if (p.grabbed || p.velocity != Vec3::Zero()) return false;
    }
    return obstacles.empty();
  }

  struct ClothFrame {
    int steps = 0;
    double last_dt = 0.0;  // s
    bool capped = false;   // more than max_substeps steps were needed
  };

  // Advances one cloth through a frame.
  ClothFrame advance_cloth(ClothEntry& e, double duration) {
    ClothData& d = e.data;
    const bool check_energy = conserves_energy(d);
    const double energy_before = check_energy ? detail::energy(d.model, d.x, d.v).total() : 0.0;
    detail::StepContext ctx = context(e);
    ClothFrame out;
    bool healthy = true;
    if (stepping.method == Method::dopri5) {
      double t = 0.0;
      const double cap = step_cap(d);
      double h = d.dopri_h > 0.0 ? std::min(d.dopri_h, cap) : cap;
      while (t < duration && healthy) {
        if (out.steps == stepping.max_substeps) {
          out.capped = true;
          healthy = diverge(d, t, "dopri5 needed more than max_substeps steps in one frame");
          break;
        }
        const double step = std::min(h, duration - t);
        steer_grabs(e, step);
        double h_next = step;
        switch (detail::step_dopri5(ctx, e.ws, d.x, d.v, step, stepping.tolerance, h_next)) {
          case detail::TrialStep::accepted:
            t += step;
            move_pins(d, step);
            healthy = after_step(e, step, t);
            ++out.steps;
            out.last_dt = step;
            // Keep the controller's proposal unless the step was cut short by the frame's end.
            h = std::min(cap, step < h ? std::max(h_next, h) : h_next);
            break;
          case detail::TrialStep::rejected:
            h = h_next;
            if (!(h > 1e-14)) healthy = diverge(d, t, "dopri5 step size underflow");
            break;
          case detail::TrialStep::non_finite:
            healthy = diverge(d, t, "non-finite state");
            break;
        }
      }
      d.dopri_h = h;
    } else {
      const int n = substeps(d, duration);
      out.capped = stepping.substeps == 0 && duration / n > step_cap(d) * (1.0 + 1e-12);
      const double h = duration / n;
      for (int k = 0; k < n && healthy; ++k) {
        steer_grabs(e, h);
        detail::step_fixed(stepping.method, ctx, e.ws, d.x, d.v, h);
        move_pins(d, h);
        healthy = after_step(e, h, (k + 1) * h);
        ++out.steps;
      }
      out.last_dt = h;
    }
    if (healthy) healthy = check_frame(e, duration, check_energy, energy_before);
    if (healthy) {
      keep_as_good(e);
      update_sleep(e, duration);
    }
    return out;
  }

  // The state at the end of a healthy frame, kept for restore_last_good; copied band by band.
  void keep_as_good(ClothEntry& e) {
    ClothData& d = e.data;
    const int bands = static_cast<int>(e.bands.size());
    auto copy_rows = [&](int t) {
      const auto [r0, r1] = detail::band_rows(t, bands, d.model.ny);
      const Eigen::Index begin = static_cast<Eigen::Index>(r0) * d.model.nx;
      const Eigen::Index count = static_cast<Eigen::Index>(r1 - r0) * d.model.nx;
      d.good_x.middleRows(begin, count) = d.x.middleRows(begin, count);
      d.good_v.middleRows(begin, count) = d.v.middleRows(begin, count);
    };
    parallel_for(executor, bands, copy_rows);
    d.good_pins = d.pins;
  }

  // Checks done once per frame: strain (also catching non-finite positions) and, for an
  // energy-conserving cloth, energy growth.
  bool check_frame(ClothEntry& e, double duration, bool check_energy, double energy_before) {
    ClothData& d = e.data;
    const int bands = static_cast<int>(e.bands.size());
    auto strain_rows = [&](int t) {
      const auto [r0, r1] = detail::band_rows(t, bands, d.model.ny);
      e.bands[t].strain = detail::max_structural_strain(d.model, d.x, r0, r1);
      if (stepping.auto_dt) e.bands[t].load = detail::max_spring_load(d.model, d.x, e.spans, r0, r1);
    };
    parallel_for(executor, bands, strain_rows);
    double strain = 0.0;
    bool finite = true;
    for (const BandResult& b : e.bands) {
      finite = finite && std::isfinite(b.strain);
      strain = std::max(strain, b.strain);
    }
    if (!finite) return diverge(d, duration, "non-finite position");
    if (strain > limits.max_strain) return diverge(d, duration, format_reason("strain", strain, "", limits.max_strain));
    if (check_energy) {
      const Energy after = detail::energy(d.model, d.x, d.v);
      const double growth = (after.total() - energy_before) / detail::energy_scale(d.model, after);
      if (growth > limits.energy_growth) {
        return diverge(d, duration, format_reason("energy growth", growth * 100.0, " %", limits.energy_growth * 100.0));
      }
    }
    // In auto mode keep the estimate honest as tension builds up and as the springs align: it
    // only ever grows more cautious, until the next rebuild.
    if (stepping.auto_dt) {
      detail::SpringLoad load;
      for (const BandResult& b : e.bands) {
        load.stiffness = std::max(load.stiffness, b.load.stiffness);
        load.damping = std::max(load.damping, b.load.damping);
      }
      const Alignment now = alignment(d, load);
      const Alignment tolerance = alignment_tolerance();
      Alignment& used = d.stability_alignment;
      const bool aligned =
          now.stiffness > tolerance.stiffness * used.stiffness || now.damping > tolerance.damping * used.damping;
      if (strain > 1.1 * d.stability_strain + 1e-6 || aligned) {
        d.stability_strain = std::max(strain, d.stability_strain);
        used = {std::max(now.stiffness, used.stiffness), std::max(now.damping, used.damping)};
        d.stability = estimate_stability(d.model, stepping.method, d.stability_strain, used);
      }
    }
    return true;
  }

  bool moving_obstacle_near(const Aabb& box, double duration) const {
    for (const auto& [id, o] : obstacles) {
      if (o.velocity == Vec3::Zero()) continue;
      Aabb grown = box;  // conservative: the cloth's box grown by the distance o moves this frame
      grown.lo.array() -= o.velocity.norm() * duration;
      grown.hi.array() += o.velocity.norm() * duration;
      if (may_touch(o, grown)) return true;
    }
    return false;
  }

  void update_sleep(ClothEntry& e, double duration) {
    ClothData& d = e.data;
    bool calm = sleep.enabled && d.max_speed < sleep.speed;
    for (const Pin& p : d.pins) calm = calm && !p.grabbed && p.velocity == Vec3::Zero();
    if (calm && !obstacles.empty()) calm = !moving_obstacle_near(detail::bounds(d.x), duration);
    d.calm_time = calm ? d.calm_time + duration : 0.0;
    if (d.calm_time >= sleep.duration) {
      d.asleep = true;
      d.sleep_box = detail::bounds(d.x);
    }
  }
};

Simulation::Simulation() : m_world(std::make_unique<World>()) {}
Simulation::~Simulation() = default;

ClothId Simulation::add_cloth(const ClothSpec& spec) {
  const ClothId id = m_world->next_cloth++;
  m_world->cloths[id];
  reset_cloth(id, spec);
  return id;
}

void Simulation::reset_cloth(ClothId id, const ClothSpec& unresolved) {
  assert(validate(unresolved).empty());
  const ClothSpec spec = resolve_lattice(unresolved);
  ClothEntry& e = m_world->cloth(id);
  ClothData& d = e.data;
  d.spec = spec;
  d.model = make_cloth_model(spec);
  d.x = initial_positions(spec);
  d.v = Field3::Zero(d.x.rows(), 3);
  d.health = ClothHealth{};  // a rebuilt cloth starts healthy
  d.pins.clear();
  for (int p : pin_preset_particles(spec.pins, spec.nx, spec.ny)) d.pins.push_back({p, d.x.row(p).transpose()});
  d.good_x = d.x;
  d.good_v = d.v;
  d.good_pins = d.pins;
  m_world->rebuild(e);
}

void Simulation::remove_cloth(ClothId id) { m_world->cloths.erase(id); }
bool Simulation::has_cloth(ClothId id) const { return m_world->cloths.count(id) > 0; }

std::vector<ClothId> Simulation::cloth_ids() const {
  std::vector<ClothId> ids;
  for (const auto& [id, e] : m_world->cloths) ids.push_back(id);
  return ids;
}

const ClothSpec& Simulation::spec(ClothId id) const { return m_world->cloth(id).data.spec; }
const ClothModel& Simulation::model(ClothId id) const { return m_world->cloth(id).data.model; }
const Field3& Simulation::positions(ClothId id) const { return m_world->cloth(id).data.x; }
const Field3& Simulation::velocities(ClothId id) const { return m_world->cloth(id).data.v; }

void Simulation::set_state(ClothId id, const Field3& positions, const Field3& velocities) {
  ClothEntry& e = m_world->cloth(id);
  assert(positions.rows() == e.data.x.rows() && velocities.rows() == e.data.v.rows());
  e.data.x = positions;
  e.data.v = velocities;
  e.data.health.diverged = false;  // a new state is a fresh start
  e.data.health.reason.clear();
  for (Pin& pin : e.data.pins) {  // pins stay on their prescribed motion, from where they are put
    pin.position = positions.row(pin.particle).transpose();
    e.data.v.row(pin.particle) = pin.velocity.transpose().array();
  }
  m_world->rebuild(e);
}

void Simulation::set_material(ClothId id, const Material& material) {
  ClothEntry& e = m_world->cloth(id);
  e.data.spec.material = material;
  apply_material(e.data.model, material);
  m_world->rebuild(e);
}

void Simulation::set_forces(ClothId id, const ExternalForces& forces) {
  ClothEntry& e = m_world->cloth(id);
  e.data.spec.forces = forces;
  e.data.model.forces = forces;
  m_world->rebuild(e);
}

void Simulation::set_particle_mass(ClothId id, double mass) {
  ClothEntry& e = m_world->cloth(id);
  e.data.spec.particle_mass = mass;
  e.data.spec.areal_density = 0.0;
  e.data.model.mass = mass;
  m_world->rebuild(e);
}

namespace {
std::vector<Pin>::iterator find_pin(std::vector<Pin>& pins, int particle) {
  return std::lower_bound(pins.begin(), pins.end(), particle, [](const Pin& pin, int p) { return pin.particle < p; });
}

// Pins (or re-pins) one particle on its prescribed motion; the caller rebuilds.
void set_pin(ClothData& d, int particle, const Vec3& position, const Vec3& velocity) {
  assert(particle >= 0 && particle < d.model.particle_count());
  auto it = find_pin(d.pins, particle);
  if (it == d.pins.end() || it->particle != particle) it = d.pins.insert(it, Pin{particle});
  *it = Pin{particle, position, velocity};
  d.x.row(particle) = position.transpose().array();
  d.v.row(particle) = velocity.transpose().array();
}
}  // namespace

void Simulation::pin(ClothId id, int particle, const Vec3& position, const Vec3& velocity) {
  ClothEntry& e = m_world->cloth(id);
  set_pin(e.data, particle, position, velocity);
  m_world->rebuild(e);
}

void Simulation::pin_at_rest(ClothId id, int particle) { pin_at_rest(id, std::vector<int>{particle}); }

void Simulation::pin_at_rest(ClothId id, const std::vector<int>& particles) {
  ClothEntry& e = m_world->cloth(id);
  for (int p : particles) set_pin(e.data, p, e.data.x.row(p).transpose(), Vec3::Zero());
  m_world->rebuild(e);
}

void Simulation::set_pin_preset(ClothId id, PinPreset preset) {
  ClothEntry& e = m_world->cloth(id);
  e.data.pins.clear();
  e.data.spec.pins = preset;
  for (int p : pin_preset_particles(preset, e.data.model.nx, e.data.model.ny)) {
    e.data.pins.push_back({p, e.data.x.row(p).transpose()});
    e.data.v.row(p).setZero();
  }
  m_world->rebuild(e);
}

void Simulation::unpin(ClothId id, int particle) {
  ClothEntry& e = m_world->cloth(id);
  auto it = find_pin(e.data.pins, particle);
  if (it != e.data.pins.end() && it->particle == particle) e.data.pins.erase(it);
  m_world->rebuild(e);
}

void Simulation::unpin_all(ClothId id) {
  ClothEntry& e = m_world->cloth(id);
  e.data.pins.clear();
  m_world->rebuild(e);
}

void Simulation::grab(ClothId id, int particle, const Vec3& target) {
  ClothEntry& e = m_world->cloth(id);
  assert(particle >= 0 && particle < e.data.model.particle_count());
  auto it = find_pin(e.data.pins, particle);
  if (it != e.data.pins.end() && it->particle == particle && it->grabbed) {
    it->target = target;  // a drag in progress: only the target moves
    World::wake(e);
    return;
  }
  if (it == e.data.pins.end() || it->particle != particle) {
    it = e.data.pins.insert(it, Pin{particle, e.data.x.row(particle).transpose()});
  }
  it->grabbed = true;
  it->target = target;
  m_world->rebuild(e);
}

void Simulation::release(ClothId id, int particle) {
  ClothEntry& e = m_world->cloth(id);
  auto it = find_pin(e.data.pins, particle);
  if (it == e.data.pins.end() || it->particle != particle || !it->grabbed) return;
  // The particle leaves with the velocity it was dragged at.
  e.data.v.row(particle) = it->velocity.transpose().array();
  e.data.pins.erase(it);
  m_world->rebuild(e);
}

const std::vector<Pin>& Simulation::pins(ClothId id) const { return m_world->cloth(id).data.pins; }

ObstacleId Simulation::add_obstacle(const Obstacle& obstacle) {
  assert(validate(obstacle).empty());
  const ObstacleId id = m_world->next_obstacle++;
  m_world->obstacles[id] = obstacle;
  m_world->placed.reserve(m_world->obstacles.size());
  m_world->culled.reserve(m_world->obstacles.size());
  m_world->wake_all();
  return id;
}

void Simulation::update_obstacle(ObstacleId id, const Obstacle& obstacle) {
  assert(validate(obstacle).empty() && has_obstacle(id));
  m_world->obstacles[id] = obstacle;
  m_world->wake_all();
}

void Simulation::remove_obstacle(ObstacleId id) {
  m_world->obstacles.erase(id);
  m_world->wake_all();
}

bool Simulation::has_obstacle(ObstacleId id) const { return m_world->obstacles.count(id) > 0; }
const Obstacle& Simulation::obstacle(ObstacleId id) const { return m_world->obstacles.at(id); }

std::vector<ObstacleId> Simulation::obstacle_ids() const {
  std::vector<ObstacleId> ids;
  for (const auto& [id, o] : m_world->obstacles) ids.push_back(id);
  return ids;
}

void Simulation::set_stepping(const Stepping& stepping) {
  assert(validate(stepping).empty());
  m_world->stepping = stepping;
  for (auto& [id, e] : m_world->cloths) m_world->rebuild(e);
}

const Stepping& Simulation::stepping() const { return m_world->stepping; }

FrameReport Simulation::advance(double duration) {
  World& w = *m_world;
  FrameReport report;
  for (auto& [id, e] : w.cloths) {
    ClothData& d = e.data;
    if (d.health.diverged) continue;
    if (d.asleep) {
      if (!w.moving_obstacle_near(d.sleep_box, duration)) {
        ++w.counters.sleeping_skips;
        continue;
      }
      World::wake(e);
    }
    const World::ClothFrame frame = w.advance_cloth(e, duration);
    report.substeps = std::max(report.substeps, frame.steps);
    if (frame.steps > 0) report.dt = frame.last_dt;
    report.substeps_capped = report.substeps_capped || frame.capped;
    if (d.health.diverged) report.diverged.push_back(id);
  }
  for (auto& [id, o] : w.obstacles) o.center += duration * o.velocity;
  w.time += duration;
  return report;
}

double Simulation::time() const { return m_world->time; }
const StabilityEstimate& Simulation::stability(ClothId id) const { return m_world->cloth(id).data.stability; }
int Simulation::substeps_for(ClothId id, double duration) const {
  return m_world->substeps(m_world->cloth(id).data, duration);
}

const ClothHealth& Simulation::health(ClothId id) const { return m_world->cloth(id).data.health; }

void Simulation::restore_last_good(ClothId id) {
  ClothEntry& e = m_world->cloth(id);
  e.data.x = e.data.good_x;
  e.data.v = e.data.good_v;
  e.data.pins = e.data.good_pins;
  e.data.health.diverged = false;
  e.data.health.reason.clear();
  m_world->rebuild(e);
}

void Simulation::set_health_limits(const HealthLimits& limits) { m_world->limits = limits; }
const HealthLimits& Simulation::health_limits() const { return m_world->limits; }

void Simulation::set_sleep(const SleepSettings& settings) {
  m_world->sleep = settings;
  m_world->wake_all();
}
const SleepSettings& Simulation::sleep_settings() const { return m_world->sleep; }

void Simulation::set_skips(const Skips& skips) {
  m_world->skips = skips;
  for (auto& [id, e] : m_world->cloths) m_world->reallocate(e);  // results do not depend on them
}
const Skips& Simulation::skips() const { return m_world->skips; }
bool Simulation::asleep(ClothId id) const { return m_world->cloth(id).data.asleep; }
void Simulation::wake(ClothId id) { World::wake(m_world->cloth(id)); }

Energy Simulation::energy(ClothId id) const {
  const ClothData& d = m_world->cloth(id).data;
  return detail::energy(d.model, d.x, d.v);
}

double Simulation::max_strain(ClothId id) const {
  const ClothData& d = m_world->cloth(id).data;
  return detail::max_structural_strain(d.model, d.x);
}

Aabb Simulation::cloth_bounds(ClothId id) const { return detail::bounds(m_world->cloth(id).data.x); }
const WorkCounters& Simulation::counters() const { return m_world->counters; }
void Simulation::reset_counters() { m_world->counters = WorkCounters{}; }

void Simulation::set_executor(Executor* executor, int min_parallel_particles) {
  m_world->executor = executor;
  m_world->min_parallel_particles = min_parallel_particles;
  for (auto& [id, e] : m_world->cloths) m_world->reallocate(e);  // results do not depend on it
}

std::shared_ptr<const Simulation::Snapshot> Simulation::snapshot() const {
  auto s = std::make_shared<Snapshot>();
  for (const auto& [id, e] : m_world->cloths) {
    s->cloths[id] = e.data;
    if (e.ws.accel_valid) s->verlet_accel[id] = e.ws.accel;
  }
  s->obstacles = m_world->obstacles;
  s->next_cloth = m_world->next_cloth;
  s->next_obstacle = m_world->next_obstacle;
  s->time = m_world->time;
  s->stepping = m_world->stepping;
  return s;
}

void Simulation::restore(const Snapshot& s) {
  World& w = *m_world;
  w.stepping = s.stepping;
  w.cloths.clear();
  for (const auto& [id, data] : s.cloths) {
    ClothEntry& e = w.cloths[id];
    e.data = data;
    w.reallocate(e);
    e.ws.invalidate();  // dopri5's first stage is recomputed, to the same bits, from (x, v)
    if (auto it = s.verlet_accel.find(id); it != s.verlet_accel.end()) {
      e.ws.accel = it->second;
      e.ws.accel_valid = true;
    }
  }
  w.obstacles = s.obstacles;
  w.placed.reserve(w.obstacles.size());
  w.culled.reserve(w.obstacles.size());
  w.next_cloth = s.next_cloth;
  w.next_obstacle = s.next_obstacle;
  w.time = s.time;
}

}  // namespace drape
