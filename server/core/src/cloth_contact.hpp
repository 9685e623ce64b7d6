#pragma once
// Contact between cloth surfaces, of a cloth with itself and between cloths, after every contact
// interval (frame.cpp: the steps in which features can close by at most half a lattice spacing
// while the surfaces are apart, one step while they touch).
//
// Features are the lattice's particles, triangles (cell (i, j) with a = (i, j), b = (i+1, j),
// c = (i, j+1), d = (i+1, j+1) gives (a, b, d) and (a, d, c)) and edges (ab, ac, ad). A contact
// is a point-triangle or an edge-edge pair of features that share no particle.
//
// The interval's steps have moved every particle from x0 (the state before them) to x1; below, "the
// step" is the whole interval, of duration h, as the pass sees it. Three stages follow,
// each over the candidate pairs that the broad phase (patch_tree.hpp) finds from the boxes swept
// from x0 to x1:
//  1. Response, a speculative contact per pair (Catto 2013, after Bridson, Fedkiw and Anderson
//     2002's repulsions): with the closest points at x0 as weights w_k (contact_geometry.hpp),
//     their distance d0 and unit normal n, the gap at the end of the step is predicted as
//       g = d0 + n . sum_k w_k (x1_k - x0_k).
//     A pair whose g would fall below its thickness d (the mean of the two cloths') gets a
//     normal correction of g up to d (or, for a pair already closer than d, up to d0 + h
//     kRecoverySpeed, so that an overlap is undone gently), shared over its particles as
//     w_k / m_k, with pinned particles immovable; then Coulomb friction on the pair's
//     tangential relative displacement over the step: it is removed while it is at most mu_s
//     times the normal correction (sticking), and shortened by mu_k times it otherwise. The
//     pairs are visited in a fixed order, kIterations times (projected Gauss-Seidel, the total
//     normal correction of a pair kept >= 0), and once more from the lowest pair to the highest
//     moving only the upper feature of each (shock propagation, for piles of layers; see
//     shock_sweep); each moved particle's velocity changes by its
//     position's change / h, and then each pair that acted gets a velocity impulse: an
//     approaching relative normal velocity is taken away (an inelastic contact), with Coulomb
//     friction on the relative tangential velocity bounded by it (kIterations sweeps again).
//     A point whose projection falls outside the face at x0 (or edges whose lines meet beyond
//     their ends) but inside it at x1 has slid onto it during the step: it takes the frame of
//     x1, its normal turned to the side the features started on. When the response moved a
//     particle by half a thickness or more, the pairs are found again from the new positions and
//     those its moves brought close get a response too (kResponseRounds in all), so that one
//     layer pushed away from another is not left inside a third. A particle that an obstacle
//     pushed out at the interval's last step (ContactMember::held, with the obstacle's outward
//     normal m) keeps m . (x - x_before) >= 0 and m . (v - v_before) >= 0 through the sweeps
//     (projected after each change), so a stack on a floor is lifted from below rather than
//     pressed into it, which the next step's obstacle contact would undo by squeezing it.
//  2. Guarantee. Every candidate pair is certified never to touch as its particles move linearly
//     from x0 to their final positions (certify_apart). By induction from an intersection-free
//     state, a motion in which no point-triangle and no edge-edge pair touches leaves no two
//     non-adjacent triangles intersecting (the first contact of two triangles that start apart
//     is one of those pairs), whatever the speed, the method or the step.
//  3. Fallback, counted, for the pairs that cannot be certified: their particles are gathered
//     into impact zones (Provot 1997; Bridson et al. 2002), unions of the pairs' particles, and
//     each zone moves as one rigid translation by its mass-weighted mean displacement, which
//     keeps every distance within it (a pinned particle in a zone imposes its displacement; two
//     pins of different displacements cannot both be kept, which is reported as a failure).
//     The broad phase and the certificate run again until every pair is certified; a zone can
//     only grow, so this ends.
// The candidates are found in parallel (contact_pairs.cpp: fixed chunks of leaf pairs, their lists
// joined in the chunks' order, so the same pairs come in the same order on any number of
// threads); the response, the certificate and the zones run in a fixed order on the calling
// thread. The results do not depend on the number of threads.

#include <cstdint>
#include <utility>
#include <vector>

#include "contact_geometry.hpp"
#include "drape/core/simulation.hpp"
#include "patch_tree.hpp"

namespace drape::detail {

constexpr int kIterations = 8;
constexpr double kConverged =
    1e-6;  // a sweep that changes no separation by more than this (of the thickness) ends them
constexpr double kRecoverySpeed = 0.1;       // m/s, the most an overlap is undone per second
constexpr double kCertifiedFraction = 1e-3;  // certificate margin, a fraction of the thickness
constexpr int kResponseRounds = 3;  // responses per pass, each to the pairs found after the last
constexpr int kMostZoneRounds = 64;
constexpr double kShockCos = 0.5;  // rows whose normal is within 60 degrees of up (or down) get shock propagation
constexpr double kShockLeastShare = 0.2;  // of a row's W that its upper feature must hold to move alone
constexpr double kInside = 0.01;  // a response's reach past a face's or an edge's end, of its size
constexpr int kLeafPairsPerTask = 16;  // the narrow phase's chunk of leaf pairs (fixed: results never depend on it)

// Where and along what a pair's response acts (see contact_frame): the separation
//   s = sum_k w_k x_k  (as in Closest),  distance = n . s >= 0 at x0,
// with n the unit normal from the second feature towards the first; a zero normal: none.
struct Contact {
  std::array<double, 4> w{};
  Vec3 normal = Vec3::Zero();
  double distance = 0.0;  // m
};
Contact contact_frame(PairKind kind, const std::array<Vec3, 4>& x0);

// One cloth taking part in a contact pass.
struct ContactMember {
  const ClothModel* model = nullptr;
  const std::vector<Pin>* pins = nullptr;
  const Field3* x0 = nullptr;  // (n x 3) state before the step, m
  Field3* x = nullptr;         // (n x 3) after it, m; changed in place
  Field3* v = nullptr;         // (n x 3) m/s; changed in place
  PatchTree* tree = nullptr;
  ContactStats* stats = nullptr;  // added to
  // (particle, outward unit normal) of the particles an obstacle holds at x (its last contacts):
  // the response does not push them into it.
  const std::vector<std::pair<int, Vec3>>* held = nullptr;
  bool searches_self = false;     // this step: not a flat whole
  bool touching = false;          // out: some candidate pair has a feature of it (surfaces touch)
  bool touched = false;           // out: some particle was moved
  bool failed = false;            // out: a contact could not be resolved
};

// A particle's positions at the step's start and end, side by side: the fields are n x 3 and
// column-major, with a particle's coordinates n apart, and the narrow phase reads a candidate's
// four particles at both ends, thousands of times per leaf pair.
struct Swept {
  Vec3 from, to;  // x0, x1 (m)
};

// The features a leaf patch owns: every particle, triangle and edge belongs to exactly one leaf,
// so each pair of features is found once. A leaf owns the cells of its rectangle, the particles
// at their (i, j) corners (and those of the lattice's last row and column), and the edges ab, ac,
// ad leaving its particles.
struct Feature {
  int p[3];
  Aabb box;  // swept from x0 to x1, grown by half the cloth's thickness
};
struct LeafFeatures {
  std::vector<Feature> points, triangles, edges;
  void gather(const PatchTree& tree, int node, const std::vector<Swept>& swept, double margin);
};

// Two leaves whose boxes overlap (or one leaf with itself): members ma and mb, nodes a and b.
struct LeafPair {
  int ma, a, mb, b;
};

class ContactSolver {
 public:
  // Resolves the contacts of the members over a step of h seconds: each member's self-contact
  // (if its model has self_collision) and, with params.enabled, contact between members.
  // The narrow phase runs on executor's threads (if not null) in fixed chunks of leaf pairs,
  // merged in their order: the same pairs in the same order on any number of threads.
  void resolve(std::vector<ContactMember>& members, const ClothContact& params, const Skips& skips, double h,
               Executor* executor, WorkCounters& counters);

 private:
  struct Ref {
    int member;
    int particle;
  };
  struct Pair {
    PairKind kind;
    Ref p[4];
    Contact contact;   // the response's frame, at x0
    double thickness;  // m
    int local[4];      // the particles' places in the response's copies
    double share[4];   // w_k / m_k, 1/kg
    double weight;     // W = sum_k w_k^2 / m_k, 1/kg (0: no response)
    double lower;      // the least n . sum_k w_k (x_k - x0_k), m
  };
  // An acting pair as the sweeps read it, packed (a pair's change c moves particle k by
  // coefficient_k c = (share_k / W) c).
  struct SweepRow {
    int local[4];
    double w[4];
    double coefficient[4];                // 1/1: share_k / W
    Vec3 normal;                          // unit
    double lower;                         // m
    double normal_total = 0.0;            // accumulated normal correction, m (> 0: the pair acted)
    double impulse_total = 0.0;           // accumulated normal velocity change, m/s
    Vec3 tangent_total = Vec3::Zero();    // accumulated friction correction, m
    Vec3 tangent_impulse = Vec3::Zero();  // accumulated friction velocity change, m/s
  };

  void find_pairs(const ClothContact& params, const Skips& skips);
  void self_pairs(int member, int node, const Skips& skips);
  void touching_pairs(int member, int a, int b, const Skips& skips);
  void distant_pairs(int ma, int a, int mb, int b, const Skips& skips);
  void pack_swept();
  void narrow_phase();
  // The candidates of one leaf pair, appended to out; returns the feature box tests made.
  std::uint64_t leaf_pair_candidates(const LeafPair& leaves, std::vector<Pair>& out) const;
  void add_pair(PairKind kind, int ma, const int* pa, int mb, const int* pb, std::vector<Pair>& out) const;
  std::uint64_t respond(double h, const ClothContact& params);
  int certify_and_zone(double h);  // the uncertified pairs found; their zones applied
  void mark_uncertified();
  static Vec3 relative(const SweepRow& row, const std::vector<Vec3>& q, const std::vector<Vec3>* base);
  void hold(int local, Vec3& q, const Vec3& from) const;
  void shock_sweep();  // on m_q, after the position sweeps
  double sweep(std::vector<Vec3>& q, const std::vector<Vec3>* base, const std::vector<Vec3>& held_from, bool velocities,
               const ClothContact& params);
  Ref ref_of(int slot) const;
  Vec3 x0(Ref r) const { return m_members[r.member].x0->row(r.particle).transpose(); }
  Vec3 x(Ref r) const { return m_members[r.member].x->row(r.particle).transpose(); }
  Vec3 v(Ref r) const { return m_members[r.member].v->row(r.particle).transpose(); }
  int slot(Ref r) const { return m_offset[r.member] + r.particle; }
  int member_of(int slot) const;
  double inverse_mass(Ref r) const {
    if (m_pinned[slot(r)]) return 0.0;
    const ClothModel& m = *m_members[r.member].model;
    return m.weights ? m_inverse_mass[r.member] * m.weights->inverse_share[r.particle] : m_inverse_mass[r.member];
  }
  int find(int s);

  ContactMember* m_members = nullptr;
  int m_member_count = 0;
  std::vector<int> m_offset;           // (members + 1) first slot of each member's particles
  std::vector<char> m_pinned;          // per slot
  std::vector<double> m_inverse_mass;  // per member, of an inner particle, 1/kg
  std::vector<Pair> m_pairs;
  std::vector<SweepRow> m_rows;  // the pairs the response sweeps
  std::vector<int> m_row_pair;   // per row, its pair
  std::vector<std::pair<double, int>> m_shock_order;  // (height, row) of the rows along gravity
  // The response's compact copies of the pairs' particles.
  std::vector<int> m_local;                            // per slot, its local index (-1: none)
  std::vector<int> m_slots;                            // per local index, its slot
  std::vector<Vec3> m_q, m_base, m_start, m_velocity;  // x, x0, x before the response (m); v (m/s)
  std::vector<Vec3> m_velocity_start;                  // v before the velocity sweeps (m/s)
  std::vector<int> m_hold_of;                          // per local index, its hold's normal (-1: none)
  std::vector<Vec3> m_hold_normal;                     // outward unit normals of the obstacles' holds
  std::vector<int> m_parent;                           // impact zones: union-find over slots (empty until needed)
  std::vector<int> m_zone_slots;                       // slots in some zone
  std::vector<char> m_zoned;                           // per slot: in some zone
  std::vector<Vec3> m_zone_sum;                        // per zone root: sum of m dx (kg m), or the pins' dx (m)
  std::vector<double> m_zone_mass;                     // per zone root: sum of m (kg), or -1 with a pin
  // Per member and tree node, the leaf's features as gathered by search m_search.
  struct CachedFeatures {
    LeafFeatures features;
    long search = -1;
  };
  std::vector<std::vector<CachedFeatures>> m_features;
  std::vector<std::vector<Swept>> m_swept;  // per member and particle, as of this search
  std::vector<char> m_involved;             // per member: in some leaf pair of this search
  long m_search = 0;
  Executor* m_executor = nullptr;
  std::vector<LeafPair> m_leaf_pairs;  // this search's, in the traversal's order
  std::vector<std::pair<int, int>> m_to_gather;  // (member, node) of the leaves whose features it needs
  struct Chunk {                       // one narrow-phase task's output
    std::vector<Pair> pairs;
    std::uint64_t tests = 0;
  };
  std::vector<Chunk> m_chunks;
  std::uint64_t m_tests = 0;       // feature box tests
  std::uint64_t m_node_tests = 0;  // tree node box tests
  double m_largest_move = 0.0;  // m, the farthest the response moved a particle
};

}  // namespace drape::detail
