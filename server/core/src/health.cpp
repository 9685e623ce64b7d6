// The health of a cloth: obstacle contacts and the speed check after every step, strain and
// energy growth after every frame, and the stable-step estimate kept honest.

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "contact.hpp"
#include "world.hpp"

namespace drape {
namespace {

std::string format_reason(const char* what, double value, const char* unit, double limit) {
  char text[160];
  std::snprintf(text, sizeof text, "%s %.3g%s above the limit of %.3g%s", what, value, unit, limit, unit);
  return text;
}

}  // namespace

// Collisions against the obstacles (as they are at frame time t_end), after which each row's
// largest speed is noted for the health check (check_step).
void Simulation::World::resolve_obstacles(ClothEntry& e, double h, double t_end) {
  ClothData& d = e.data;
  const int nx = d.model.nx;
  const int ny = d.model.ny;
  const int bands = static_cast<int>(e.bands.size());
  placed.clear();
  placed_before.clear();
  culled.clear();
  bool any_touch = false;
  if (!obstacles.empty()) {
    auto bound_rows = [&](int t) {
      const auto [r0, r1] = detail::band_rows(t, bands, ny);
      e.bands[t].box = detail::bounds(d.model, d.x, r0, r1);
    };
    parallel_for(executor, bands, bound_rows);
    Aabb box = e.bands[0].box;
    for (const BandResult& b : e.bands) {
      box.lo = box.lo.cwiseMin(b.box.lo);
      box.hi = box.hi.cwiseMax(b.box.hi);
    }
    for (const auto& [id, o] : obstacles) {
      const Obstacle now = moved(o, t_end);
      const bool cull = skips.obstacle_culling && !may_touch(now, box);
      placed.push_back(now);
      placed_before.push_back(moved(o, t_end - h));
      culled.push_back(cull);
      any_touch = any_touch || !cull;
      if (cull) ++counters.obstacles_culled;
    }
  }
  // Without contacts, the speeds the step noted as it wrote each row are still those of the
  // state; otherwise they are noted here, after the contacts, band by band.
  const bool speeds_noted = e.ws.row_speeds_valid && !any_touch;
  e.ws.row_speeds_valid = false;
  e.held.clear();
  if (!speeds_noted) {
    const detail::MutableFieldView v = detail::mutable_view(d.v);
    auto check_rows = [&](int t) {
      const auto [r0, r1] = detail::band_rows(t, bands, ny);
      BandResult& r = e.bands[t];
      r.tests = 0;
      r.contacts = 0;
      r.held.clear();
      if (any_touch) resolve_contacts(e, h, r0, r1, r);
      for (int j = r0; j < r1; ++j) detail::note_row_speeds(e.spans, nx, v, j, e.ws);
    };
    parallel_for(executor, bands, check_rows);
    std::uint64_t contacts = 0;
    for (const BandResult& r : e.bands) {
      counters.collision_tests += r.tests;
      contacts += r.contacts;
      e.held.insert(e.held.end(), r.held.begin(), r.held.end());
    }
    if (contacts > 0) e.ws.invalidate();  // the cached accelerations no longer match (x, v)
  }
}

// Notes each row's largest speed again, after the cloth contacts have changed velocities.
void Simulation::World::note_speeds(ClothEntry& e) {
  const int bands = static_cast<int>(e.bands.size());
  const detail::MutableFieldView v = detail::mutable_view(e.data.v);
  auto note_rows = [&](int t) {
    const auto [r0, r1] = detail::band_rows(t, bands, e.data.model.ny);
    for (int j = r0; j < r1; ++j) detail::note_row_speeds(e.spans, e.data.model.nx, v, j, e.ws);
  };
  parallel_for(executor, bands, note_rows);
}

// The per-step health check on the speeds noted for each row. Returns false if the cloth
// diverged.
bool Simulation::World::check_step(ClothEntry& e, double t_end) {
  ClothData& d = e.data;
  const int ny = d.model.ny;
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
// each through the face it came in by over the step (penetration(), obstacle.hpp),
// counting tests and contacts in r. A culled obstacle cannot hold a particle that is still
// inside the cloth's box, only one that an earlier contact of this pass has moved: it is
// tested then, so that culling changes nothing.
void Simulation::World::resolve_contacts(ClothEntry& e, double h, int r0, int r1, BandResult& r) {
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
          const Vec3 before = e.ws.x_out.row(p).transpose();  // at the step's start
          if (auto hit = penetration(placed_before[k], before, o, position, false)) {
            Vec3 x = position;
            Vec3 u = d.v.row(p).transpose();
            detail::resolve_contact(o, *hit, before, h, x, u);
            d.x.row(p) = x.transpose().array();
            d.v.row(p) = u.transpose().array();
            ++r.contacts;
            r.held.emplace_back(p, hit->normal);
            moved = true;
          }
        }
      }
    });
  }
}

// Records the cloth's largest speed after a step; false (a divergence) if it is not finite or
// above the limit.
bool Simulation::World::check_speed(ClothData& d, double max_speed2, bool finite, double t_end) {
  d.max_speed = std::sqrt(max_speed2);
  if (!finite) return diverge(d, t_end, "non-finite velocity");
  if (d.max_speed > limits.max_speed) {
    return diverge(d, t_end, format_reason("speed", d.max_speed, " m/s", limits.max_speed));
  }
  return true;
}

bool Simulation::World::diverge(ClothData& d, double t_offset, std::string reason) {
  d.health.diverged = true;
  d.health.time = time + t_offset;
  d.health.reason = std::move(reason);
  ++d.health.divergence_count;
  return false;
}

// A cloth whose energy physics conserves: no damping, no wind, no moving pins, no contact.
bool Simulation::World::conserves_energy(const ClothData& d) const {
  const ClothModel& m = d.model;
  if (m.forces.damping > 0.0) return false;
  if (m.forces.wind.model != WindModel::none && m.forces.wind.coefficient > 0.0) return false;
  for (const SpringFamily& f : m.springs) {
    if (f.damping > 0.0) return false;
  }
  for (const BendingFamily& b : m.bending) {
    if (b.damping > 0.0) return false;
  }
  for (const Pin& p : d.pins) {
    if (p.grabbed || p.velocity != Vec3::Zero() || p.angular_velocity != Vec3::Zero()) return false;
  }
  return obstacles.empty();
}

// Checks done once per frame: strain (also catching non-finite positions) and, for an
// energy-conserving cloth, energy growth.
bool Simulation::World::check_frame(ClothEntry& e, double duration, bool check_energy, double energy_before) {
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

}  // namespace drape
