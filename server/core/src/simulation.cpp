#include "drape/core/simulation.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <sstream>

#include "shape.hpp"
#include "world.hpp"

namespace drape {
namespace {

// The most of the springs' alignment (see Alignment) ever left to the auto step's safety factor.
constexpr double kMostAlignmentTolerance = 1.25;


std::vector<Pin>::iterator find_pin(std::vector<Pin>& pins, int particle) {
  return std::lower_bound(pins.begin(), pins.end(), particle, [](const Pin& pin, int p) { return pin.particle < p; });
}

// Pins (or re-pins) one particle on its prescribed motion; the caller rebuilds.
void set_pin(ClothData& d, const Pin& pin) {
  assert(pin.particle >= 0 && pin.particle < d.model.particle_count() && d.model.present(pin.particle));
  auto it = find_pin(d.pins, pin.particle);
  if (it == d.pins.end() || it->particle != pin.particle) it = d.pins.insert(it, Pin{pin.particle});
  *it = pin;
  d.x.row(pin.particle) = pin.position.transpose().array();
  d.v.row(pin.particle) = pin.velocity.transpose().array();
}
}  // namespace

int Simulation::World::bands_for(const ClothModel& m) const {
  if (executor == nullptr || m.particle_count() < min_parallel_particles) return 1;
  return std::max(1, std::min(executor->concurrency(), m.ny / 4));
}

// Sizes a cloth's buffers for its lattice, the method and the thread count, and applies the
// skips, keeping its state, its estimate and its cached accelerations.
void Simulation::World::reallocate(ClothEntry& e) {
  ClothData& d = e.data;
  const int bands = bands_for(d.model);
  e.ws.allocate(d.model.nx, d.model.ny, d.model.cut.get(), bands, stepping.method);
  e.bands.assign(bands, BandResult{});
  e.spans.build(d.model.nx, d.model.ny, d.model.cut.get(), d.pins, skips.pinned_particles);
  if (!e.tree.fits(d.model.nx, d.model.ny, d.model.cut)) e.tree.build(d.model.nx, d.model.ny, d.model.cut);
  e.tree.forget_end_cones();
  d.model.skip_inactive_terms = skips.inactive_terms;
}

// After a change of model, state, pins or method: buffers, a new stable-step estimate, a fresh
// dopri5 controller (an implicit method's keeps its proposal), no BDF2 history, no cached
// accelerations; wakes the cloth.
void Simulation::World::rebuild(ClothEntry& e) {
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
  // dopri5 tries the step cap again (a rejection costs it one step); an implicit method keeps its
  // error control's last proposal: a whole frame, where its Newton iteration is least sure to
  // converge, would cost it one to four failed solves.
  if (!is_implicit(stepping.method)) d.next_h = 0.0;
  d.history.h = 0.0;  // BDF2 starts again (with a backward Euler step)
  e.ws.invalidate();
  wake(e);
}

// How far the alignment may grow before the estimate follows it. A step of safety * stable_dt
// stays stable while a stiffness ratio R raises the frequency by sqrt(R) <= 1 / safety and a
// damping ratio R raises the damping rate by R <= 1 / safety; half of that margin (in ratio,
// 1 / safety for stiffness and 1 / sqrt(safety) for damping), at most
// kMostAlignmentTolerance, is left to it.
Alignment Simulation::World::alignment_tolerance() const {
  const double s = stepping.safety;
  return {std::clamp(1.0 / s, 1.0, kMostAlignmentTolerance),
          std::clamp(1.0 / std::sqrt(s), 1.0, kMostAlignmentTolerance)};
}

// The cloth's spring load in its current shape against its rest lattice's. Ratios within the
// tolerance count as 1, as do non-finite ones.
Alignment Simulation::World::alignment(const ClothData& d, const detail::SpringLoad& load) const {
  const auto ratio = [](double now, double rest, double tolerance) {
    const double r = now / rest;
    return rest > 0.0 && std::isfinite(r) && r > tolerance ? r : 1.0;
  };
  const Alignment tolerance = alignment_tolerance();
  return {ratio(load.stiffness, d.rest_load.stiffness, tolerance.stiffness),
          ratio(load.damping, d.rest_load.damping, tolerance.damping)};
}

// The largest step of a cloth, s: dt, or with auto_dt the smaller of dt and safety * stable_dt for
// a method with a stability limit, or for an implicit method the error control's proposal.
double Simulation::World::step_cap(const ClothData& d) const {
  if (!stepping.auto_dt) return stepping.dt;
  if (is_implicit(stepping.method)) return d.next_h > 0.0 ? std::min(stepping.dt, d.next_h) : stepping.dt;
  if (d.stability.stable_dt > 0.0) return std::min(stepping.dt, stepping.safety * d.stability.stable_dt);
  return stepping.dt;
}

int Simulation::World::substeps(const ClothData& d, double duration) const {
  if (stepping.substeps > 0) return std::min(stepping.substeps, stepping.max_substeps);
  const double n = std::ceil(duration / step_cap(d) * (1.0 - 1e-12));
  return static_cast<int>(std::clamp(n, 1.0, static_cast<double>(stepping.max_substeps)));
}

Simulation::Simulation() : m_world(std::make_unique<World>()) {}
Simulation::~Simulation() = default;

ClothId Simulation::add_cloth(const ClothSpec& spec) {
  const ClothId id = m_world->next_cloth++;
  m_world->cloths[id].id = id;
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
  d.next_h = 0.0;            // and its error control from the step cap
  d.pins.clear();
  for (int p : pin_preset_particles(spec.pins, d.model)) d.pins.push_back({p, d.x.row(p).transpose()});
  for (const EdgePin& edge : spec.edge_pins) {
    const std::vector<int> particles = edge_particles(edge.edge, d.model);
    Vec3 pivot = Vec3::Zero();
    for (int p : particles) pivot += d.x.row(p).transpose().matrix();
    pivot /= static_cast<double>(particles.size());
    for (int p : particles) {
      Pin pin{p, d.x.row(p).transpose()};
      pin.pivot = pivot;
      pin.angular_velocity = edge.angular_velocity;
      pin.turn_left = edge.angle > 0.0 ? edge.angle : std::numeric_limits<double>::infinity();
      set_pin(d, pin);
    }
  }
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
  const Field3 before = e.data.x;
  e.data.x = positions;
  e.data.v = velocities;
  if (e.data.model.cut) {  // a cut cloth's absent particles stay where they are, at rest
    for (int p = 0; p < e.data.model.particle_count(); ++p) {
      if (e.data.model.present(p)) continue;
      e.data.x.row(p) = before.row(p);
      e.data.v.row(p).setZero();
    }
  }
  e.data.health.diverged = false;  // a new state is a fresh start
  e.data.health.reason.clear();
  for (Pin& pin : e.data.pins) {  // pins stay on their prescribed motion, from where they are put
    pin.position = positions.row(pin.particle).transpose();
    e.data.v.row(pin.particle) = pin.velocity.transpose().array();
  }
  m_world->rebuild(e);
}

void Simulation::set_material(ClothId id, const Material& material) {
  ClothSpec spec = m_world->cloth(id).data.spec;
  spec.material = material;
  spec.fabric.reset();
  set_mechanics(id, spec);
}

void Simulation::set_mechanics(ClothId id, const ClothSpec& spec) {
  ClothEntry& e = m_world->cloth(id);
  ClothSpec& kept = e.data.spec;
  kept.material = spec.material;
  kept.fabric = spec.fabric;
  kept.overrides = spec.overrides;
  kept.particle_mass = spec.particle_mass;
  kept.areal_density = spec.areal_density;
  assert(validate(kept).empty());
  const ClothModel rebuilt = make_cloth_mechanics(kept);  // the cut is kept
  ClothModel& model = e.data.model;
  model.springs = rebuilt.springs;
  model.bending = rebuilt.bending;
  model.mass = rebuilt.mass;
  if (model.lumped != rebuilt.lumped) {  // a fabric given per-spring values, or the reverse
    model.lumped = rebuilt.lumped;
    model.weights = model.cut || model.lumped
                        ? detail::lattice_weights(model.cut.get(), model.nx, model.ny, model.lumped)
                        : nullptr;
  }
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

void Simulation::set_surface(ClothId id, std::optional<double> thickness, bool self_collision) {
  ClothEntry& e = m_world->cloth(id);
  e.data.spec.thickness = thickness;
  e.data.spec.self_collision = self_collision;
  const ClothModel surface = make_cloth_mechanics(e.data.spec);
  e.data.model.thickness = surface.thickness;
  e.data.model.self_collision = self_collision;
  World::wake(e);
}


void Simulation::pin(ClothId id, int particle, const Vec3& position, const Vec3& velocity) {
  ClothEntry& e = m_world->cloth(id);
  set_pin(e.data, Pin{particle, position, velocity});
  m_world->rebuild(e);
}

void Simulation::pin_at_rest(ClothId id, int particle) { pin_at_rest(id, std::vector<int>{particle}); }

void Simulation::pin_at_rest(ClothId id, const std::vector<int>& particles) {
  ClothEntry& e = m_world->cloth(id);
  for (int p : particles) set_pin(e.data, Pin{p, e.data.x.row(p).transpose()});
  m_world->rebuild(e);
}

void Simulation::set_pin_preset(ClothId id, PinPreset preset) {
  ClothEntry& e = m_world->cloth(id);
  e.data.pins.clear();
  e.data.spec.pins = preset;
  for (int p : pin_preset_particles(preset, e.data.model)) {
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
  assert(particle >= 0 && particle < e.data.model.particle_count() && e.data.model.present(particle));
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
  m_world->placed_before.reserve(m_world->obstacles.size());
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
  // Another method or tolerance starts its error control afresh (from the step cap).
  const bool control_changed =
      stepping.method != m_world->stepping.method || stepping.tolerance != m_world->stepping.tolerance;
  m_world->stepping = stepping;
  for (auto& [id, e] : m_world->cloths) {
    if (control_changed) e.data.next_h = 0.0;
    m_world->rebuild(e);
  }
}

const Stepping& Simulation::stepping() const { return m_world->stepping; }

std::string validate(const ClothContact& c) {
  const auto in = [](double x, double lo, double hi) { return std::isfinite(x) && x >= lo && x <= hi; };
  std::ostringstream out;
  if (!in(c.static_friction, 0.0, 100.0) || !in(c.kinetic_friction, 0.0, c.static_friction)) {
    out << "cloth_contact friction must satisfy 0 <= kinetic_friction <= static_friction <= 100, got "
        << c.kinetic_friction << " and " << c.static_friction;
  }
  return out.str();
}

void Simulation::set_cloth_contact(const ClothContact& contact) {
  assert(validate(contact).empty());
  m_world->cloth_contact = contact;
  m_world->wake_all();
}
const ClothContact& Simulation::cloth_contact() const { return m_world->cloth_contact; }
const ContactStats& Simulation::contact_stats(ClothId id) const { return m_world->cloth(id).data.contact; }

FrameReport Simulation::advance(double duration) { return m_world->advance(duration); }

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

Aabb Simulation::cloth_bounds(ClothId id) const {
  const ClothData& d = m_world->cloth(id).data;
  return detail::bounds(d.model, d.x);
}
const WorkCounters& Simulation::counters() const { return m_world->counters; }
void Simulation::reset_counters() { m_world->counters = WorkCounters{}; }

void Simulation::set_executor(Executor* executor, int min_parallel_particles) {
  m_world->executor = executor;
  m_world->min_parallel_particles = min_parallel_particles;
  for (auto& [id, e] : m_world->cloths) m_world->reallocate(e);  // results do not depend on it
}

void Simulation::set_clock(const Clock* clock) { m_world->clock = clock; }

}  // namespace drape
