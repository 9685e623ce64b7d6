// The candidate pairs of contact between cloth surfaces (see cloth_contact.hpp): the patch trees'
// traversal to pairs of leaves whose boxes overlap, then, per pair of leaves, the pairs of
// features whose swept boxes overlap and whose distance can come within their thickness.
#include <algorithm>
#include <cmath>
#include <initializer_list>

#include "cloth_contact.hpp"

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

// Six comparisons without a branch (the inner loops test hundreds of boxes per leaf pair).
inline bool overlap(const Aabb& a, const Aabb& b) {
  return (a.lo.x() <= b.hi.x()) & (b.lo.x() <= a.hi.x()) & (a.lo.y() <= b.hi.y()) & (b.lo.y() <= a.hi.y()) &
         (a.lo.z() <= b.hi.z()) & (b.lo.z() <= a.hi.z());
}

// The features of `from` whose boxes overlap `box`, as pointers into it; a leaf owns at most
// (kLeafCells + 1)^2 points, 2 kLeafCells^2 triangles and 3 (kLeafCells + 1)^2 edges.
constexpr int kMostLeafFeatures = 3 * (kLeafCells + 1) * (kLeafCells + 1);
struct Near {
  const Feature* f[kMostLeafFeatures];
  int n = 0;
};
void near(const std::vector<Feature>& from, const Aabb& box, Near& out) {
  out.n = 0;
  for (const Feature& f : from) {
    out.f[out.n] = &f;
    out.n += overlap(f.box, box) ? 1 : 0;
  }
}

}  // namespace

void LeafFeatures::gather(const PatchTree& tree, int node, const std::vector<Swept>& swept, double margin) {
  points.clear();
  triangles.clear();
  edges.clear();
  const PatchTree::Node& n = tree.node(node);
  const int nx = tree.nx(), ny = tree.ny();
  const LatticeCut* cut = tree.cut();  // a cut lattice's features are those of its kept cells
  const auto kept = [&](int ci, int cj) { return !cut || (ci >= 0 && cj >= 0 && cut->kept_cell(ci, cj, nx)); };
  const auto box_of = [&](std::initializer_list<int> ps) {
    Aabb b;
    for (int p : ps) {
      b.lo = b.lo.cwiseMin(swept[p].from).cwiseMin(swept[p].to);
      b.hi = b.hi.cwiseMax(swept[p].from).cwiseMax(swept[p].to);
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
      if (cut && !cut->present(a)) continue;  // and so is every edge from it
      points.push_back({{a, -1, -1}, box_of({a})});
      // An edge along u is kept with a cell above or below it, along v with one right or left.
      if (i + 1 < nx && (kept(i, j) || kept(i, j - 1))) edges.push_back({{a, b, -1}, box_of({a, b})});
      if (j + 1 < ny && (kept(i, j) || kept(i - 1, j))) edges.push_back({{a, c, -1}, box_of({a, c})});
      if (i + 1 < nx && j + 1 < ny && kept(i, j)) edges.push_back({{a, d, -1}, box_of({a, d})});
    }
  }
  for (int j = n.cj0; j < n.cj1; ++j) {
    for (int i = n.ci0; i < n.ci1; ++i) {
      const int a = j * nx + i, b = a + 1, c = a + nx, d = c + 1;
      if (cut && !cut->kept_cell(i, j, nx)) continue;
      triangles.push_back({{a, b, d}, box_of({a, b, d})});
      triangles.push_back({{a, d, c}, box_of({a, d, c})});
    }
  }
}

// The traversal collects the leaf pairs (serially: it is a small part of the work); the narrow
// phase then gathers the leaves' features and tests their pairs, in parallel.
void ContactSolver::find_pairs(const ClothContact& params, const Skips& skips) {
  m_pairs.clear();
  m_leaf_pairs.clear();
  ++m_search;
  // A member's tree is refitted if it may meet another member, or itself unless it stays flat.
  const bool between = params.enabled && m_member_count > 1;
  for (int k = 0; k < m_member_count; ++k) {
    ContactMember& m = m_members[k];
    const double thickness = m.model->thickness;
    m.searches_self = m.model->self_collision && !(skips.flat_patches && m.tree->stays_flat(*m.x0, *m.x, thickness));
    if (between || m.searches_self) m.tree->refit(*m.x0, *m.x, thickness);
  }
  for (int k = 0; k < m_member_count; ++k) {
    if (m_members[k].searches_self) self_pairs(k, 0, skips);
  }
  if (between) {
    for (int k = 0; k < m_member_count; ++k) {
      for (int l = k + 1; l < m_member_count; ++l) {
        if (!m_members[k].tree->empty() && !m_members[l].tree->empty()) distant_pairs(k, 0, l, 0, skips);
      }
    }
  }
  narrow_phase();
}

// Candidates within one node of a cloth: none if its cone is flat; otherwise those within each
// child and between each two children (which touch).
void ContactSolver::self_pairs(int member, int node, const Skips& skips) {
  const PatchTree& tree = *m_members[member].tree;
  const PatchTree::Node& n = tree.node(node);
  if (skips.flat_patches && n.cone.flat()) return;
  if (n.children == 0) return m_leaf_pairs.push_back({member, node, member, node});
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
  ++m_node_tests;
  if (!overlap(na.box, nb.box)) return;
  if (skips.flat_patches && merge(na.cone, nb.cone).flat()) return;
  if (na.children == 0 && nb.children == 0) return m_leaf_pairs.push_back({member, a, member, b});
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
  const bool tested = leaves || ma == mb || skips.distant_cloths;
  m_node_tests += tested ? 1 : 0;
  if (tested && !overlap(na.box, nb.box)) return;
  if (leaves) return m_leaf_pairs.push_back({ma, a, mb, b});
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

// The positions of every member that some leaf pair involves, packed for the narrow phase, in
// parallel over fixed blocks of particles.
void ContactSolver::pack_swept() {
  constexpr int kBlock = 4096;  // particles per task
  if (m_swept.size() < static_cast<std::size_t>(m_member_count)) m_swept.resize(m_member_count);
  m_involved.assign(m_member_count, 0);
  for (const LeafPair& lp : m_leaf_pairs) m_involved[lp.ma] = m_involved[lp.mb] = 1;
  for (int k = 0; k < m_member_count; ++k) {
    if (!m_involved[k]) continue;
    const Field3& x0 = *m_members[k].x0;
    const Field3& x1 = *m_members[k].x;
    std::vector<Swept>& swept = m_swept[k];
    const int n = static_cast<int>(x0.rows());
    swept.resize(n);
    auto pack = [&](int t) {
      for (int p = t * kBlock; p < std::min(n, (t + 1) * kBlock); ++p) {
        swept[p] = {x0.row(p).transpose(), x1.row(p).transpose()};
      }
    };
    parallel_for(m_executor, (n + kBlock - 1) / kBlock, pack);
  }
}

// Each leaf's features are gathered once per search (in parallel over the leaves), then the leaf
// pairs are tested in chunks of kLeafPairsPerTask, each chunk's candidates kept in its own list
// and the lists joined in the chunks' order.
void ContactSolver::narrow_phase() {
  if (m_features.size() < static_cast<std::size_t>(m_member_count)) m_features.resize(m_member_count);
  for (int k = 0; k < m_member_count; ++k) {
    if (m_features[k].size() < m_members[k].tree->node_count()) m_features[k].resize(m_members[k].tree->node_count());
  }
  if (m_leaf_pairs.empty()) return;
  pack_swept();
  m_to_gather.clear();
  for (const LeafPair& lp : m_leaf_pairs) {
    for (const auto& [member, node] : {std::pair{lp.ma, lp.a}, std::pair{lp.mb, lp.b}}) {
      CachedFeatures& c = m_features[member][node];
      if (c.search == m_search) continue;
      c.search = m_search;
      m_to_gather.emplace_back(member, node);
    }
  }
  const int gather_tasks = static_cast<int>((m_to_gather.size() + kLeafPairsPerTask - 1) / kLeafPairsPerTask);
  auto gather = [&](int t) {
    const std::size_t end = std::min(m_to_gather.size(), static_cast<std::size_t>(t + 1) * kLeafPairsPerTask);
    for (std::size_t k = static_cast<std::size_t>(t) * kLeafPairsPerTask; k < end; ++k) {
      const auto [member, node] = m_to_gather[k];
      const ContactMember& m = m_members[member];
      m_features[member][node].features.gather(*m.tree, node, m_swept[member], 0.5 * m.model->thickness);
    }
  };
  parallel_for(m_executor, gather_tasks, gather);

  const int tasks = static_cast<int>((m_leaf_pairs.size() + kLeafPairsPerTask - 1) / kLeafPairsPerTask);
  if (m_chunks.size() < static_cast<std::size_t>(tasks)) m_chunks.resize(tasks);
  auto test = [&](int t) {
    Chunk& chunk = m_chunks[t];
    chunk.pairs.clear();
    chunk.tests = 0;
    const std::size_t end = std::min(m_leaf_pairs.size(), static_cast<std::size_t>(t + 1) * kLeafPairsPerTask);
    for (std::size_t k = static_cast<std::size_t>(t) * kLeafPairsPerTask; k < end; ++k) {
      chunk.tests += leaf_pair_candidates(m_leaf_pairs[k], chunk.pairs);
    }
  };
  parallel_for(m_executor, tasks, test);
  for (int t = 0; t < tasks; ++t) {
    m_pairs.insert(m_pairs.end(), m_chunks[t].pairs.begin(), m_chunks[t].pairs.end());
    m_tests += m_chunks[t].tests;
  }
}

// The feature pairs of two leaves (or of one leaf with itself) whose swept boxes overlap: each
// leaf's features are first sifted by the other leaf's box (which holds all of its features'),
// then the survivors are tested pairwise.
std::uint64_t ContactSolver::leaf_pair_candidates(const LeafPair& leaves, std::vector<Pair>& out) const {
  const int ma = leaves.ma, mb = leaves.mb;
  const bool same_cloth = ma == mb;
  const bool same_leaf = same_cloth && leaves.a == leaves.b;
  const LeafFeatures& fa = m_features[ma][leaves.a].features;
  const LeafFeatures& fb = m_features[mb][leaves.b].features;
  const Aabb& box_a = m_members[ma].tree->node(leaves.a).box;
  const Aabb& box_b = m_members[mb].tree->node(leaves.b).box;
  std::uint64_t tests = 0;
  Near points, triangles;
  const auto points_on_triangles = [&](const LeafFeatures& p_leaf, int mp, const LeafFeatures& t_leaf, int mt,
                                       const Aabb& p_box, const Aabb& t_box) {
    near(p_leaf.points, t_box, points);
    near(t_leaf.triangles, p_box, triangles);
    tests += p_leaf.points.size() + t_leaf.triangles.size() + static_cast<std::uint64_t>(points.n) * triangles.n;
    for (int i = 0; i < points.n; ++i) {
      const Feature& p = *points.f[i];
      for (int j = 0; j < triangles.n; ++j) {
        const Feature& t = *triangles.f[j];
        if (!overlap(p.box, t.box)) continue;
        if (same_cloth && shares_particle(p.p, 1, t.p, 3)) continue;
        add_pair(PairKind::point_triangle, mp, p.p, mt, t.p, out);
      }
    }
  };
  points_on_triangles(fa, ma, fb, mb, box_a, box_b);
  if (!same_leaf) points_on_triangles(fb, mb, fa, ma, box_b, box_a);
  Near edges_a, edges_b;
  near(fa.edges, box_b, edges_a);
  near(fb.edges, box_a, edges_b);
  tests += fa.edges.size() + fb.edges.size();
  for (int e = 0; e < edges_a.n; ++e) {
    const Feature& ea = *edges_a.f[e];
    for (int f = same_leaf ? e + 1 : 0; f < edges_b.n; ++f) {
      const Feature& eb = *edges_b.f[f];
      ++tests;
      if (!overlap(ea.box, eb.box)) continue;
      if (same_cloth && shares_particle(ea.p, 2, eb.p, 2)) continue;
      add_pair(PairKind::edge_edge, ma, ea.p, mb, eb.p, out);
    }
  }
  return tests;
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

void ContactSolver::add_pair(PairKind kind, int ma, const int* pa, int mb, const int* pb, std::vector<Pair>& out) const {
  const Ref p[4] = {{ma, pa[0]},
                    kind == PairKind::point_triangle ? Ref{mb, pb[0]} : Ref{ma, pa[1]},
                    kind == PairKind::point_triangle ? Ref{mb, pb[1]} : Ref{mb, pb[0]},
                    {mb, pb[kind == PairKind::point_triangle ? 2 : 1]}};
  const double thickness = 0.5 * (m_members[ma].model->thickness + m_members[mb].model->thickness);
  // A pair whose features stay farther apart than their thickness over the whole step needs
  // neither a response nor a certificate: with m the motion bound of certify_apart, the
  // distance never falls below its value at the step's middle minus m.
  std::array<Vec3, 4> at, end, motion, middle;
  Vec3 mean = Vec3::Zero();
  for (int k = 0; k < 4; ++k) {
    const Swept& swept = m_swept[p[k].member][p[k].particle];
    at[k] = swept.from;
    end[k] = swept.to;
    middle[k] = 0.5 * (at[k] + end[k]);
    motion[k] = end[k] - at[k];
    mean += 0.25 * motion[k];
  }
  double m2 = 0.0;
  for (int k = 0; k < 4; ++k) m2 = std::max(m2, (motion[k] - mean).squaredNorm());
  if (closest(kind, middle).distance > thickness + std::sqrt(m2) * (1.0 + 1e-12)) return;
  Pair& pair = out.emplace_back();
  pair.kind = kind;
  std::copy(p, p + 4, pair.p);
  pair.thickness = thickness;
  pair.contact = contact_frame(kind, at);
  // A point that slides onto a face (or edges that slide across each other) during the step has
  // no frame at x0; the frame of the step's end then holds it, its normal turned to the side
  // the features started on (so that a pair that crossed is pushed back, not through). A pair
  // with a frame at neither end (parallel edges, a point beside the face at both ends) gets no
  // response but stays a candidate: the certificate must see every pair that may touch.
  if (pair.contact.normal == Vec3::Zero()) {
    Contact c = contact_frame(kind, end);
    if (c.normal == Vec3::Zero()) return;  // pair.contact stays without a frame
    Vec3 separation = Vec3::Zero();
    for (int k = 0; k < 4; ++k) separation += c.w[k] * at[k];
    c.distance = c.normal.dot(separation);
    if (c.distance < 0.0) {
      c.normal = -c.normal;
      c.distance = -c.distance;
    }
    pair.contact = c;
  }
}

}  // namespace drape::detail
