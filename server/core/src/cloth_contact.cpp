#include "cloth_contact.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>

namespace drape::detail {
namespace {

bool shares_particle(const int* a, int na, const int* b, int nb) {
  for (int s = 0; s < na; ++s) {
    for (int t = 0; t < nb; ++t) {
      if (a[s] == b[t]) return true;
    }
  }
  return false;
}

}  // namespace

void LeafFeatures::gather(const PatchTree& tree, int node, const Field3& x0, const Field3& x1, double margin) {
  points.clear();
  triangles.clear();
  edges.clear();
  const PatchTree::Node& n = tree.node(node);
  const int nx = tree.nx(), ny = tree.ny();
  const auto box_of = [&](std::initializer_list<int> ps) {
    Aabb b;
    for (int p : ps) {
      for (int c = 0; c < 3; ++c) {
        b.lo[c] = std::min(b.lo[c], std::min(x0(p, c), x1(p, c)));
        b.hi[c] = std::max(b.hi[c], std::max(x0(p, c), x1(p, c)));
      }
    }
    b.lo.array() -= margin;
    b.hi.array() += margin;
    return b;
  };
  const int i_end = n.ci1 + (n.ci1 == nx - 1 ? 1 : 0);
  const int j_end = n.cj1 + (n.cj1 == ny - 1 ? 1 : 0);
  for (int j = n.cj0; j < j_end; ++j) {
    for (int i = n.ci0; i < i_end; ++i) {
      const int a = j * nx + i, b = a + 1, c = a + nx, d = c + 1;
      points.push_back({{a, -1, -1}, box_of({a})});
      if (i + 1 < nx) edges.push_back({{a, b, -1}, box_of({a, b})});
      if (j + 1 < ny) edges.push_back({{a, c, -1}, box_of({a, c})});
      if (i + 1 < nx && j + 1 < ny) edges.push_back({{a, d, -1}, box_of({a, d})});
    }
  }
  for (int j = n.cj0; j < n.cj1; ++j) {
    for (int i = n.ci0; i < n.ci1; ++i) {
      const int a = j * nx + i, b = a + 1, c = a + nx, d = c + 1;
      triangles.push_back({{a, b, d}, box_of({a, b, d})});
      triangles.push_back({{a, d, c}, box_of({a, d, c})});
    }
  }
}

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

// A leaf's features with their boxes, gathered once per search.
const LeafFeatures& ContactSolver::features(int member, int node) {
  CachedFeatures& c = m_features[member][node];  // sized by find_pairs
  if (c.search != m_search) {
    const ContactMember& m = m_members[member];
    c.features.gather(*m.tree, node, *m.x0, *m.x, 0.5 * m.model->thickness);
    c.search = m_search;
  }
  return c.features;
}

void ContactSolver::find_pairs(const ClothContact& params, const Skips& skips) {
  m_pairs.clear();
  ++m_search;
  if (m_features.size() < static_cast<std::size_t>(m_member_count)) m_features.resize(m_member_count);
  for (int k = 0; k < m_member_count; ++k) {
    if (m_features[k].size() < m_members[k].tree->node_count()) m_features[k].resize(m_members[k].tree->node_count());
  }
  // A member's tree is refitted if it may meet another member, or itself unless it stays flat.
  const bool between = params.enabled && m_member_count > 1;
  for (int k = 0; k < m_member_count; ++k) {
    ContactMember& m = m_members[k];
    m.searches_self = m.model->self_collision && !(skips.flat_patches && m.tree->stays_flat(*m.x0, *m.x));
    if (between || m.searches_self) m.tree->refit(*m.x0, *m.x, 0.5 * m.model->thickness);
  }
  for (int k = 0; k < m_member_count; ++k) {
    if (m_members[k].searches_self) self_pairs(k, 0, skips);
  }
  if (!between) return;
  for (int k = 0; k < m_member_count; ++k) {
    for (int l = k + 1; l < m_member_count; ++l) {
      if (!m_members[k].tree->empty() && !m_members[l].tree->empty()) distant_pairs(k, 0, l, 0, skips);
    }
  }
}

// Candidates within one node of a cloth: none if its cone is flat; otherwise those within each
// child and between each two children (which touch).
void ContactSolver::self_pairs(int member, int node, const Skips& skips) {
  const PatchTree& tree = *m_members[member].tree;
  const PatchTree::Node& n = tree.node(node);
  if (skips.flat_patches && n.cone.flat()) return;
  if (n.children == 0) return leaf_pairs(member, node, member, node);
  for (int c = 0; c < n.children; ++c) self_pairs(member, n.child[c], skips);
  for (int c = 0; c < n.children; ++c) {
    for (int d = c + 1; d < n.children; ++d) touching_pairs(member, n.child[c], n.child[d], skips);
  }
}

// Candidates between two touching nodes of one cloth: none if their boxes miss or their union is
// flat; otherwise the larger is split.
void ContactSolver::touching_pairs(int member, int a, int b, const Skips& skips) {
  const PatchTree& tree = *m_members[member].tree;
  const PatchTree::Node& na = tree.node(a);
  const PatchTree::Node& nb = tree.node(b);
  if (!na.box.overlaps(nb.box)) return;
  if (skips.flat_patches && merge(na.cone, nb.cone).flat()) return;
  if (na.children == 0 && nb.children == 0) return leaf_pairs(member, a, member, b);
  const auto cells = [](const PatchTree::Node& n) { return (n.ci1 - n.ci0) * (n.cj1 - n.cj0); };
  const bool split_a = nb.children == 0 || (na.children > 0 && cells(na) >= cells(nb));
  const PatchTree::Node& split = split_a ? na : nb;
  const int other = split_a ? b : a;
  for (int c = 0; c < split.children; ++c) {
    const int child = split.child[c];
    if (tree.touch(child, other)) {
      touching_pairs(member, child, other, skips);
    } else {
      distant_pairs(member, child, member, other, skips);
    }
  }
}

// Candidates between nodes that do not touch (of one cloth, or of two): by their boxes. Between
// two cloths the inner nodes' boxes are tested only with the distant_cloths skip; the leaves'
// always are.
void ContactSolver::distant_pairs(int ma, int a, int mb, int b, const Skips& skips) {
  const PatchTree::Node& na = m_members[ma].tree->node(a);
  const PatchTree::Node& nb = m_members[mb].tree->node(b);
  const bool leaves = na.children == 0 && nb.children == 0;
  if ((leaves || ma == mb || skips.distant_cloths) && !na.box.overlaps(nb.box)) return;
  if (leaves) return leaf_pairs(ma, a, mb, b);
  const auto cells = [](const PatchTree::Node& n) { return (n.ci1 - n.ci0) * (n.cj1 - n.cj0); };
  const bool split_a = nb.children == 0 || (na.children > 0 && cells(na) >= cells(nb));
  const PatchTree::Node& split = split_a ? na : nb;
  for (int c = 0; c < split.children; ++c) {
    if (split_a) {
      distant_pairs(ma, split.child[c], mb, b, skips);
    } else {
      distant_pairs(ma, a, mb, split.child[c], skips);
    }
  }
}

// The feature pairs of two leaves (or of one leaf with itself) whose swept boxes overlap.
void ContactSolver::leaf_pairs(int ma, int a, int mb, int b) {
  const bool same_cloth = ma == mb;
  const bool same_leaf = same_cloth && a == b;
  const LeafFeatures& fa = features(ma, a);
  const LeafFeatures& fb = features(mb, b);
  const auto points_on_triangles = [&](const LeafFeatures& points, int mp, const LeafFeatures& triangles, int mt) {
    for (const Feature& p : points.points) {
      for (const Feature& t : triangles.triangles) {
        ++m_tests;
        if (!p.box.overlaps(t.box)) continue;
        if (same_cloth && shares_particle(p.p, 1, t.p, 3)) continue;
        add_pair(PairKind::point_triangle, mp, p.p, mt, t.p);
      }
    }
  };
  points_on_triangles(fa, ma, fb, mb);
  if (!same_leaf) points_on_triangles(fb, mb, fa, ma);
  for (std::size_t e = 0; e < fa.edges.size(); ++e) {
    for (std::size_t f = same_leaf ? e + 1 : 0; f < fb.edges.size(); ++f) {
      ++m_tests;
      if (!fa.edges[e].box.overlaps(fb.edges[f].box)) continue;
      if (same_cloth && shares_particle(fa.edges[e].p, 2, fb.edges[f].p, 2)) continue;
      add_pair(PairKind::edge_edge, ma, fa.edges[e].p, mb, fb.edges[f].p);
    }
  }
}

// The response acts along the face's normal (point-triangle) or the edges' common normal
// (edge-edge), and only where the point projects into the face, or the edges' lines meet within
// both edges, to within kInside of their size; elsewhere a neighbouring face or edge holds the
// contact, and a normal tilted towards a corner or an end would push a sliding layer back.
// Parallel edges (a common normal within 1e-6 of their lengths' product) get none either.
Contact contact_frame(PairKind kind, const std::array<Vec3, 4>& at) {
  Contact c;
  if (kind == PairKind::point_triangle) {
    const Vec3 &p = at[0], &a = at[1], &b = at[2], &q = at[3];
    const Vec3 n = (b - a).cross(q - a);
    const double n2 = n.squaredNorm();
    if (!(n2 > 0.0) || !std::isfinite(n2)) return c;
    // Barycentric coordinates of p's projection onto the plane, from the signed sub-areas.
    const double u = (b - p).cross(q - p).dot(n) / n2, v = (q - p).cross(a - p).dot(n) / n2, w = 1.0 - u - v;
    if (std::min({u, v, w}) < -kInside) return c;
    const double cu = std::max(u, 0.0), cv = std::max(v, 0.0), cw = std::max(w, 0.0), sum = cu + cv + cw;
    c.w = {1.0, -cu / sum, -cv / sum, -cw / sum};
    c.normal = n / std::sqrt(n2);
  } else {
    const Vec3 e1 = at[1] - at[0], e2 = at[3] - at[2], r = at[0] - at[2];
    const Vec3 n = e1.cross(e2);
    const double n2 = n.squaredNorm();
    if (!(n2 > 1e-12 * e1.squaredNorm() * e2.squaredNorm()) || !std::isfinite(n2)) return c;
    // The lines' closest points a + s e1 and c + t e2, from (r + s e1 - t e2) . e1 = . e2 = 0.
    const double aa = e1.squaredNorm(), bb = e1.dot(e2), ee = e2.squaredNorm(), cc = e1.dot(r), ff = e2.dot(r);
    const double denominator = aa * ee - bb * bb;
    const double s = (bb * ff - cc * ee) / denominator, t = (aa * ff - bb * cc) / denominator;
    if (std::min(s, t) < -kInside || std::max(s, t) > 1.0 + kInside) return c;
    const double cs = std::clamp(s, 0.0, 1.0), ct = std::clamp(t, 0.0, 1.0);
    c.w = {1.0 - cs, cs, -(1.0 - ct), -ct};
    c.normal = n / std::sqrt(n2);
  }
  Vec3 separation = Vec3::Zero();
  for (int k = 0; k < 4; ++k) separation += c.w[k] * at[k];
  c.distance = c.normal.dot(separation);
  if (c.distance < 0.0) {  // the normal from the second feature towards the first
    c.normal = -c.normal;
    c.distance = -c.distance;
  }
  return c;
}

void ContactSolver::add_pair(PairKind kind, int ma, const int* pa, int mb, const int* pb) {
  Pair pair;
  pair.kind = kind;
  if (kind == PairKind::point_triangle) {
    pair.p[0] = {ma, pa[0]};
    for (int k = 0; k < 3; ++k) pair.p[k + 1] = {mb, pb[k]};
  } else {
    pair.p[0] = {ma, pa[0]};
    pair.p[1] = {ma, pa[1]};
    pair.p[2] = {mb, pb[0]};
    pair.p[3] = {mb, pb[1]};
  }
  pair.thickness = 0.5 * (m_members[ma].model->thickness + m_members[mb].model->thickness);
  // A pair whose features stay farther apart than their thickness over the whole step needs
  // neither a response nor a certificate: with m the motion bound of certify_apart, the
  // distance never falls below its value at the step's middle minus m.
  std::array<Vec3, 4> at, end, middle;
  Vec3 mean = Vec3::Zero();
  for (int k = 0; k < 4; ++k) {
    at[k] = x0(pair.p[k]);
    end[k] = x(pair.p[k]);
    middle[k] = 0.5 * (at[k] + end[k]);
    mean += 0.25 * (end[k] - at[k]);
  }
  double m = 0.0;
  for (int k = 0; k < 4; ++k) m = std::max(m, (end[k] - at[k] - mean).norm());
  if (closest(kind, middle).distance > pair.thickness + m * (1.0 + 1e-12)) return;
  pair.contact = contact_frame(kind, at);
  m_pairs.push_back(pair);
}

// Stage 1, the speculative contacts (see cloth_contact.hpp). Returns the pairs that acted.
// One projected Gauss-Seidel sweep of Coulomb contacts over the acting pairs, on a per-particle
// quantity q (compact, indexed by the pairs' local particles): each pair's relative quantity
//   r = sum_k w_k (q_k - base_k)
// must keep n . r >= pair.lower; the accumulated normal change N >= 0 is what that takes, and
// the accumulated tangential change T cancels the tangential part of r while |T| <= mu_s N and
// is mu_k N long against it otherwise. A change c of r moves particle k by (share_k / W) c.
double ContactSolver::sweep(std::vector<Vec3>& q, const std::vector<Vec3>* base, bool velocities,
                            const ClothContact& params) {
  double largest = 0.0;  // the largest change of any pair's r
  for (int index : m_active) {
    Pair& pair = m_pairs[index];
    double& normal = velocities ? pair.impulse_total : pair.normal_total;
    Vec3& tangential = velocities ? pair.tangent_impulse : pair.tangent_total;
    if (velocities && !(pair.normal_total > 0.0)) continue;  // only pairs that acted
    const Vec3& n = pair.contact.normal;
    Vec3 r = Vec3::Zero();
    for (int k = 0; k < 4; ++k)
      r += pair.contact.w[k] * (base ? Vec3(q[pair.local[k]] - (*base)[pair.local[k]]) : q[pair.local[k]]);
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
    for (int k = 0; k < 4; ++k) q[pair.local[k]] += (pair.share[k] / pair.weight) * change;
  }
  return largest;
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
  m_active.clear();
  for (int k = 0; k < static_cast<int>(m_pairs.size()); ++k) {
    if (m_pairs[k].weight > 0.0) m_active.push_back(k);
  }
  // Sweeps until no pair's separation changes by more than kConverged of its thickness.
  double thinnest = 1e300;
  for (const Pair& pair : m_pairs) thinnest = std::min(thinnest, pair.thickness);
  for (int iteration = 0; iteration < kIterations; ++iteration) {
    if (sweep(m_q, &m_base, false, params) <= kConverged * thinnest) break;
  }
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
  for (int iteration = 0; iteration < kIterations; ++iteration) {
    if (sweep(m_velocity, nullptr, true, params) <= kConverged * thinnest / h) break;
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
  for (const Pair& pair : m_pairs) {
    if (pair.normal_total > 0.0) {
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
      const double mass = m_members[member].model->mass;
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
                            double h, WorkCounters& counters) {
  m_members = members.data();
  m_member_count = static_cast<int>(members.size());
  m_tests = 0;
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
      ++m_members[pair.p[0].member].stats->candidates;
      if (pair.p[3].member != pair.p[0].member) ++m_members[pair.p[3].member].stats->candidates;
    }
    counters.contact_candidates += m_pairs.size();
    double thinnest = 1e300;
    for (int k = 0; k < m_member_count; ++k) thinnest = std::min(thinnest, m_members[k].model->thickness);
    const std::uint64_t acted = respond(h, params);
    counters.contacts += acted;
    // The boxes were grown by half a thickness on each side: a response that moved no particle
    // farther than that leaves every pair whose boxes swept to the new positions touch (without
    // growth) among those found. Otherwise they are found again.
    if (m_largest_move >= 0.5 * thinnest) find_pairs(params, skips);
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
}

}  // namespace drape::detail
