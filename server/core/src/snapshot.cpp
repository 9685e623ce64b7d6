// Snapshots: the whole simulated world, restored so that the run continues bit for bit.

#include "world.hpp"

namespace drape {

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
  s->cloth_contact = m_world->cloth_contact;
  return s;
}

void Simulation::restore(const Snapshot& s) {
  World& w = *m_world;
  w.stepping = s.stepping;
  w.cloth_contact = s.cloth_contact;
  w.cloths.clear();
  for (const auto& [id, data] : s.cloths) {
    ClothEntry& e = w.cloths[id];
    e.id = id;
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
  w.placed_before.reserve(w.obstacles.size());
  w.culled.reserve(w.obstacles.size());
  w.next_cloth = s.next_cloth;
  w.next_obstacle = s.next_obstacle;
  w.time = s.time;
}

}  // namespace drape
