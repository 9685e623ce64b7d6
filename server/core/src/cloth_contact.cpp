#include "cloth_contact.hpp"

#include <algorithm>
#include <cmath>

namespace drape::detail {

int ContactSolver::member_of(int s) const {
  return static_cast<int>(std::upper_bound(m_offset.begin(), m_offset.end(), s) - m_offset.begin()) - 1;
}

ContactSolver::Ref ContactSolver::ref_of(int s) const {
  const int member = member_of(s);
  return {member, s - m_offset[member]};
}

int ContactSolver::find(int s) {
  while (m_parent[s] != s) {
    m_parent[s] = m_parent[m_parent[s]];
    s = m_parent[s];
  }
  return s;
}

// A particle an obstacle holds keeps m . (q - from) >= 0 along its outward normal m, from being
// its q before the response: the layers above it are pushed away instead (the next sweeps see
// the gap it left).
void ContactSolver::hold(int local, Vec3& q, const Vec3& from) const {
  if (m_hold_of[local] < 0) return;
  const Vec3& m = m_hold_normal[m_hold_of[local]];
  const double into = m.dot(q - from);
  if (into < 0.0) q -= into * m;
}

// A row's relative quantity r = sum_k w_k (q_k - base_k), or sum_k w_k q_k without a base.
Vec3 ContactSolver::relative(const SweepRow& row, const std::vector<Vec3>& q, const std::vector<Vec3>* base) {
  Vec3 r = Vec3::Zero();
  for (int k = 0; k < 4; ++k) r += row.w[k] * (base ? Vec3(q[row.local[k]] - (*base)[row.local[k]]) : q[row.local[k]]);
  return r;
}

// Stage 1, the speculative contacts (see cloth_contact.hpp): one projected Gauss-Seidel sweep of
// Coulomb contacts over the acting pairs, on a per-particle quantity q (compact, indexed by the
// pairs' local particles): each pair's relative quantity
//   r = sum_k w_k (q_k - base_k)
// must keep n . r >= pair.lower; the accumulated normal change N >= 0 is what that takes, and
// the accumulated tangential change T cancels the tangential part of r while |T| <= mu_s N and
// is mu_k N long against it otherwise. A change c of r moves particle k by (share_k / W) c.
double ContactSolver::sweep(std::vector<Vec3>& q, const std::vector<Vec3>* base, const std::vector<Vec3>& held_from,
                            bool velocities, const ClothContact& params) {
  double largest = 0.0;  // the largest change of any pair's r
  for (SweepRow& pair : m_rows) {
    double& normal = velocities ? pair.impulse_total : pair.normal_total;
    Vec3& tangential = velocities ? pair.tangent_impulse : pair.tangent_total;
    if (velocities && !(pair.normal_total > 0.0)) continue;  // only pairs that acted
    const Vec3& n = pair.normal;
    const Vec3 r = relative(pair, q, base);
    const double lower = velocities ? 0.0 : pair.lower;
    const double total = std::max(0.0, normal + (lower - n.dot(r)));
    const double dn = total - normal;
    normal = total;
    const Vec3 after = r + dn * n;
    Vec3 tangent = tangential - (after - n.dot(after) * n);
    const double length = tangent.norm();
    if (length > params.static_friction * total)
      tangent *= length > 0.0 ? params.kinetic_friction * total / length : 0.0;
    const Vec3 change = dn * n + (tangent - tangential);
    tangential = tangent;
    if (change == Vec3::Zero()) continue;
    largest = std::max(largest, change.norm());
    for (int k = 0; k < 4; ++k) {
      const int l = pair.local[k];
      q[l] += pair.coefficient[k] * change;
      hold(l, q[l], held_from[l]);
    }
  }
  return largest;
}

// Stage 1's last position sweep, shock propagation (Guendelman, Bridson and Fedkiw 2003): the
// rows whose normal n leans along gravity's "up" u (|n . u| >= kShockCos) are visited once from
// the lowest to the highest (by the heights u . x0 of their particles, summed), and what a row
// still lacks of its bound, c = lower - n . r > 0, moves only its upper feature (the first if
// n . u > 0, the second otherwise):
//   dx_k = (share_k / W_up) c n  for k on the upper side,  W_up = sum over it of w_k share_k,
// which gives n . sum_k w_k dx_k = c. An upper feature that holds less than kShockLeastShare of
// the row's W (mostly pinned, or far heavier than the lower one) would so throw its free
// particle by many times c; that row shares c over both features as the sweeps do (with equal
// masses and no pin the upper share is at least 1/4). A layer so never pushes the one it rests
// on back down: the Gauss-Seidel sweeps above share each correction between the layers, and
// through a stack of layers their corrections spread by about a layer per sweep, which leaves
// the top of a pile short of its bound after a landing; in height order one visit settles the
// pile from the bottom up. Without gravity there is no up, and no such sweep.
void ContactSolver::shock_sweep() {
  Vec3 up = Vec3::Zero();
  for (int k = 0; k < m_member_count; ++k) up -= m_members[k].model->forces.gravity;
  if (!(up.norm() > 0.0)) return;
  up.normalize();
  m_shock_order.clear();
  for (int k = 0; k < static_cast<int>(m_rows.size()); ++k) {
    const SweepRow& row = m_rows[k];
    if (std::abs(row.normal.dot(up)) < kShockCos) continue;
    double height = 0.0;
    for (int j = 0; j < 4; ++j) height += up.dot(m_base[row.local[j]]);
    m_shock_order.emplace_back(height, k);
  }
  std::sort(m_shock_order.begin(), m_shock_order.end());  // by height, then by row: a fixed order
  for (const auto& [height, k] : m_shock_order) {
    SweepRow& row = m_rows[k];
    const double lacking = row.lower - row.normal.dot(relative(row, m_q, &m_base));
    if (!(lacking > 0.0)) continue;
    // The upper side's particles are those of the first feature (w_k > 0) if n points up.
    const double side = row.normal.dot(up) > 0.0 ? 1.0 : -1.0;
    double upper_weight = 0.0;  // W_up / W
    for (int j = 0; j < 4; ++j) {
      if (side * row.w[j] > 0.0) upper_weight += row.w[j] * row.coefficient[j];
    }
    const bool upper_only = upper_weight >= kShockLeastShare;
    const double scale = upper_only ? lacking / upper_weight : lacking;
    row.normal_total += lacking;
    for (int j = 0; j < 4; ++j) {
      if (upper_only && !(side * row.w[j] > 0.0)) continue;
      const int l = row.local[j];
      m_q[l] += (scale * row.coefficient[j]) * row.normal;
      hold(l, m_q[l], m_start[l]);
    }
  }
}

// Stage 1, the speculative contacts (see cloth_contact.hpp), on compact copies of the pairs'
// particles. Returns the pairs that acted.
std::uint64_t ContactSolver::respond(double h, const ClothContact& params) {
  // Local copies: positions x (m), start positions x0 (m), velocities v (m/s).
  m_local.assign(m_offset.back(), -1);
  m_slots.clear();
  for (Pair& pair : m_pairs) {
    pair.weight = 0.0;
    for (int k = 0; k < 4; ++k) {
      const int s = slot(pair.p[k]);
      if (m_local[s] < 0) {
        m_local[s] = static_cast<int>(m_slots.size());
        m_slots.push_back(s);
      }
      pair.local[k] = m_local[s];
      pair.share[k] = pair.contact.w[k] * inverse_mass(pair.p[k]);
      pair.weight += pair.contact.w[k] * pair.share[k];
    }
    if (pair.contact.normal == Vec3::Zero()) pair.weight = 0.0;  // no response frame
    // The gap n . s at the step's end is held at the thickness d, or for a pair already closer
    // at d0 + h kRecoverySpeed (at most d): n . sum_k w_k (x_k - x0_k) >= lower.
    const double d0 = pair.contact.distance;
    const double target = d0 >= pair.thickness ? pair.thickness : std::min(pair.thickness, d0 + kRecoverySpeed * h);
    pair.lower = target - d0;
  }
  // Pairs whose gap at the step's end is more than half a thickness beyond their target are
  // left out of the sweeps (the corrections of the others rarely move a particle that far, and
  // the certificate covers every pair whatever the response did).
  for (Pair& pair : m_pairs) {
    if (!(pair.weight > 0.0)) continue;
    Vec3 r = Vec3::Zero();
    for (int k = 0; k < 4; ++k) r += pair.contact.w[k] * (x(pair.p[k]) - x0(pair.p[k]));
    if (pair.contact.normal.dot(r) > pair.lower + 0.5 * pair.thickness) pair.weight = 0.0;
  }
  const std::size_t n = m_slots.size();
  m_q.resize(n);
  m_base.resize(n);
  for (std::size_t l = 0; l < n; ++l) {
    const int member = member_of(m_slots[l]);
    const Ref r{member, m_slots[l] - m_offset[member]};
    m_q[l] = x(r);
    m_base[l] = x0(r);
  }
  m_start = m_q;
  // The particles obstacles hold, by local index.
  m_hold_of.assign(n, -1);
  m_hold_normal.clear();
  for (int k = 0; k < m_member_count; ++k) {
    if (!m_members[k].held) continue;
    for (const auto& [particle, normal] : *m_members[k].held) {
      const int l = m_local[m_offset[k] + particle];
      if (l < 0 || m_hold_of[l] >= 0) continue;  // in no pair, or held already (one normal each)
      m_hold_of[l] = static_cast<int>(m_hold_normal.size());
      m_hold_normal.push_back(normal);
    }
  }
  // The acting pairs packed in their order, so that the sweeps stream through them, swept until
  // no pair's separation changes by more than kConverged of its thickness.
  m_rows.clear();
  m_row_pair.clear();
  for (int k = 0; k < static_cast<int>(m_pairs.size()); ++k) {
    const Pair& pair = m_pairs[k];
    if (!(pair.weight > 0.0)) continue;
    SweepRow& row = m_rows.emplace_back();
    for (int j = 0; j < 4; ++j) {
      row.local[j] = pair.local[j];
      row.w[j] = pair.contact.w[j];
      row.coefficient[j] = pair.share[j] / pair.weight;
    }
    row.normal = pair.contact.normal;
    row.lower = pair.lower;
    m_row_pair.push_back(k);
  }
  double thinnest = 1e300;
  for (const Pair& pair : m_pairs) thinnest = std::min(thinnest, pair.thickness);
  for (int iteration = 0; iteration < kIterations; ++iteration) {
    if (sweep(m_q, &m_base, m_start, false, params) <= kConverged * thinnest) break;
  }
  shock_sweep();
  // Velocities follow the positions' changes, v += (x - x_before) / h. The corrections above
  // undo the motion that the step's start velocity and half its acceleration make (x - x0 =
  // v0 h + a h^2 / 2 to second order); the other half, by which the end velocity exceeds the
  // mean one, is met by a velocity impulse per pair that acted: its relative normal velocity
  // n . sum_k w_k v_k, if it still approaches, is taken away (an inelastic contact), and its
  // relative tangential velocity meets Coulomb friction bounded by that impulse, as the
  // displacements did.
  m_velocity.resize(n);
  for (std::size_t l = 0; l < n; ++l) {
    const int member = member_of(m_slots[l]);
    const Ref r{member, m_slots[l] - m_offset[member]};
    m_velocity[l] = v(r) + (m_q[l] - m_start[l]) / h;
  }
  m_velocity_start = m_velocity;
  for (int iteration = 0; iteration < kIterations; ++iteration) {
    if (sweep(m_velocity, nullptr, m_velocity_start, true, params) <= kConverged * thinnest / h) break;
  }
  m_largest_move = 0.0;
  for (std::size_t l = 0; l < n; ++l) {
    m_largest_move = std::max(m_largest_move, (m_q[l] - m_start[l]).norm());
    if (m_q[l] == m_start[l] && m_velocity[l] == v(ref_of(m_slots[l]))) continue;
    const Ref r = ref_of(m_slots[l]);
    m_members[r.member].x->row(r.particle) = m_q[l].transpose().array();
    m_members[r.member].v->row(r.particle) = m_velocity[l].transpose().array();
    m_members[r.member].touched = true;
  }
  std::uint64_t acted = 0;
  for (std::size_t k = 0; k < m_rows.size(); ++k) {
    if (m_rows[k].normal_total > 0.0) {
      const Pair& pair = m_pairs[m_row_pair[k]];
      ++acted;
      ++m_members[pair.p[0].member].stats->contacts;
      if (pair.p[3].member != pair.p[0].member) ++m_members[pair.p[3].member].stats->contacts;
    }
  }
  return acted;
}

// Stages 2 and 3: certifies every pair, gathers the particles of those that fail into impact
// zones and moves each zone rigidly. Returns the pairs that failed.
int ContactSolver::certify_and_zone(double h) {
  int failing = 0;
  for (const Pair& pair : m_pairs) {
    if (!m_parent.empty()) {  // a pair within one zone keeps its distances
      const int zone = find(slot(pair.p[0]));
      bool inside = true;
      for (int k = 0; k < 4; ++k) inside = inside && m_zoned[slot(pair.p[k])] && find(slot(pair.p[k])) == zone;
      if (inside) continue;
    }
    std::array<Vec3, 4> from, to;
    for (int k = 0; k < 4; ++k) {
      from[k] = x0(pair.p[k]);
      to[k] = x(pair.p[k]);
    }
    if (certify_apart(pair.kind, from, to, kCertifiedFraction * pair.thickness)) continue;
    ++failing;
    if (m_parent.empty()) {
      m_parent.resize(m_offset.back());
      for (int s = 0; s < m_offset.back(); ++s) m_parent[s] = s;
      m_zoned.assign(m_offset.back(), 0);
    }
    for (int k = 0; k < 4; ++k) {
      const int s = slot(pair.p[k]);
      if (!m_zoned[s]) {
        m_zoned[s] = 1;
        m_zone_slots.push_back(s);
      }
      const int a = find(slot(pair.p[0])), b = find(s);
      if (a != b) m_parent[std::max(a, b)] = std::min(a, b);
    }
  }
  if (failing == 0) return 0;
  // Each zone's displacement: its pins' if it has any (all alike, or the contact has failed),
  // otherwise the mass-weighted mean of its particles' displacements.
  std::sort(m_zone_slots.begin(), m_zone_slots.end());
  m_zone_sum.assign(m_offset.back(), Vec3::Zero());  // per root: sum m dx, or the pins' dx
  m_zone_mass.assign(m_offset.back(), 0.0);          // per root: sum m, or -1 with a pin
  for (int s : m_zone_slots) {
    const int member = member_of(s);
    const Ref r{member, s - m_offset[member]};
    const int root = find(s);
    const Vec3 dx = x(r) - x0(r);
    if (m_pinned[s]) {
      if (m_zone_mass[root] < 0.0 && (m_zone_sum[root] - dx).norm() > 1e-12 * (1.0 + dx.norm())) {
        m_members[member].failed = true;
      }
      m_zone_sum[root] = dx;
      m_zone_mass[root] = -1.0;
    } else if (m_zone_mass[root] >= 0.0) {
      const double mass = m_members[member].model->particle_mass(r.particle);
      m_zone_sum[root] += mass * dx;
      m_zone_mass[root] += mass;
    }
  }
  for (int s : m_zone_slots) {
    const int member = member_of(s);
    const int p = s - m_offset[member];
    const int root = find(s);
    const Vec3 dx = m_zone_mass[root] < 0.0 ? m_zone_sum[root] : Vec3(m_zone_sum[root] / m_zone_mass[root]);
    if (m_pinned[s]) continue;
    m_members[member].x->row(p) = m_members[member].x0->row(p) + dx.transpose().array();
    m_members[member].v->row(p) = (dx / h).transpose().array();
    m_members[member].touched = true;
  }
  return failing;
}

// The members of pairs still uncertified after the last round have failed.
void ContactSolver::mark_uncertified() {
  for (const Pair& pair : m_pairs) {
    std::array<Vec3, 4> from, to;
    for (int k = 0; k < 4; ++k) {
      from[k] = x0(pair.p[k]);
      to[k] = x(pair.p[k]);
    }
    if (certify_apart(pair.kind, from, to, kCertifiedFraction * pair.thickness)) continue;
    for (const Ref& r : pair.p) m_members[r.member].failed = true;
  }
}

void ContactSolver::resolve(std::vector<ContactMember>& members, const ClothContact& params, const Skips& skips,
                            double h, Executor* executor, WorkCounters& counters) {
  m_executor = executor;
  m_members = members.data();
  m_member_count = static_cast<int>(members.size());
  m_tests = m_node_tests = 0;
  ++counters.contact_passes;
  find_pairs(params, skips);
  if (!m_pairs.empty()) {
    // Per-particle data, only for a step that has candidates.
    m_offset.assign(members.size() + 1, 0);
    m_inverse_mass.resize(members.size());
    for (std::size_t k = 0; k < members.size(); ++k) {
      m_offset[k + 1] = m_offset[k] + members[k].model->particle_count();
      m_inverse_mass[k] = 1.0 / members[k].model->mass;
    }
    m_pinned.assign(m_offset.back(), 0);
    for (std::size_t k = 0; k < members.size(); ++k) {
      for (const Pin& pin : *members[k].pins) m_pinned[m_offset[k] + pin.particle] = 1;
    }
    m_parent.clear();
    m_zone_slots.clear();
    for (const Pair& pair : m_pairs) {
      for (const int member : {pair.p[0].member, pair.p[3].member}) m_members[member].touching = true;
      ++m_members[pair.p[0].member].stats->candidates;
      if (pair.p[3].member != pair.p[0].member) ++m_members[pair.p[3].member].stats->candidates;
    }
    counters.contact_candidates += m_pairs.size();
    double thinnest = 1e300;
    for (int k = 0; k < m_member_count; ++k) thinnest = std::min(thinnest, m_members[k].model->thickness);
    // The boxes were grown by half a thickness on each side: a response that moved no particle
    // farther than that leaves every pair whose boxes swept to the new positions touch (without
    // growth) among those found. Otherwise they are found again, and the pairs that the
    // response's moves brought within their thickness get a response of their own (at most
    // kResponseRounds in all).
    for (int round = 0; round < kResponseRounds; ++round) {
      counters.contacts += respond(h, params);
      if (m_largest_move < 0.5 * thinnest) break;
      find_pairs(params, skips);
    }
    int failing = 0;
    for (int round = 0; round < kMostZoneRounds; ++round) {
      failing = certify_and_zone(h);
      if (failing == 0) break;
      find_pairs(params, skips);  // the boxes swept to the zones' positions
    }
    if (failing > 0) mark_uncertified();
    for (int s : m_zone_slots) ++m_members[member_of(s)].stats->fallbacks;
    counters.contact_fallbacks += m_zone_slots.size();
  }
  for (int k = 0; k < m_member_count; ++k) {
    if (m_members[k].failed) ++m_members[k].stats->failures;
  }
  counters.contact_tests += m_tests;
  counters.contact_node_tests += m_node_tests;
}

}  // namespace drape::detail
