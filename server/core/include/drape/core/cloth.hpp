#pragma once
// The cloth: a rectangular lattice of particles joined by structural, shear and flex springs.

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "drape/core/forces.hpp"
#include "drape/core/material.hpp"
#include "drape/core/types.hpp"

namespace drape {

// Named pin layouts. "Top" is the last lattice row, j = ny - 1 (of a cut cloth: the last row
// that holds a present particle, and the corners and middle are those of its present particles).
enum class PinPreset {
  none,
  top_corners,  // (0, ny-1) and (nx-1, ny-1)
  top_edge,     // every particle of row ny-1
  nail,         // the single particle at the middle of the top edge
};
std::string_view pin_preset_name(PinPreset preset);
std::optional<PinPreset> parse_pin_preset(std::string_view name);

// The lattice's edges: left is column i = 0, right i = nx - 1, bottom row j = 0, top j = ny - 1.
// A cut cloth's edge is its outline's side: the first present particle of each row (left) or
// column (bottom), the last (right, top).
enum class LatticeEdge { left, right, bottom, top };
std::string_view lattice_edge_name(LatticeEdge edge);
std::optional<LatticeEdge> parse_lattice_edge(std::string_view name);

// An edge held by pins that turn together at angular_velocity omega (rad/s) about the axis along
// omega through the edge's midpoint (the mean of its particles where the cloth is built): each
// particle p circles that axis as pivot + R(omega t) (p - pivot), until it has turned by `angle`
// (then it holds still; 0: it turns on). A zero omega holds the edge still. Two opposite edges
// turned in opposite senses wring the cloth.
struct EdgePin {
  LatticeEdge edge = LatticeEdge::left;
  Vec3 angular_velocity = Vec3::Zero();  // rad/s
  double angle = 0.0;                    // rad, >= 0; 0: no end
};

// An outline the cloth is cut to, in the plane of its lattice: point (s, t) is s metres along
// u_axis and t along v_axis from particle (0, 0), so the lattice spans [0, width] x [0, height].
// A lattice particle lies inside if its rest position does (on the outline counts as inside); a
// cell is kept if its four corners are inside, and a particle is present if a kept cell holds it.
// The cloth is the union of its kept cells: a spring, bending triple or wind triangle acts only
// where kept cells carry it (see LatticeCut), and absent particles are never moved, contacted,
// measured or sent. The outline must lie within the lattice and keep at least one cell.
enum class ShapeKind { disc, ellipse, polygon };
std::string_view shape_kind_name(ShapeKind kind);
std::optional<ShapeKind> parse_shape_kind(std::string_view name);
struct ClothShape {
  ShapeKind kind = ShapeKind::disc;
  std::optional<Eigen::Vector2d> center;            // m, of a disc or an ellipse; unset: the lattice's middle
  double radius = 0.0;                              // m, of a disc
  Eigen::Vector2d radii = Eigen::Vector2d::Zero();  // m, an ellipse's semi-axes along u_axis, v_axis
  std::vector<Eigen::Vector2d> points;              // m, a polygon's corners in order (not closed: the last
                                                    // joins the first); a simple polygon of 3 to 1000 corners
};

// Everything needed to build a cloth. Particle (i, j), 0 <= i < nx, 0 <= j < ny, starts at
//   origin + (i / (nx-1)) * width * u_axis + (j / (ny-1)) * height * v_axis.
// The default is a 1 m x 1 m vertical cloth facing +z, its top edge at y = 1 m.
struct ClothSpec {
  double width = 1.0;                // m, along u_axis
  double height = 1.0;               // m, along v_axis
  int nx = 32;                       // particles along u, >= 1
  int ny = 32;                       // particles along v, >= 1 (nx * ny >= 2)
  double particles_per_metre = 0.0;  // 1/m; if > 0 it sets nx = round(width * ppm) + 1 and
                                     // ny = round(height * ppm) + 1 (see resolve_lattice)
  Vec3 origin{-0.5, 0.0, 0.0};       // m, position of particle (0, 0)
  Vec3 u_axis{1.0, 0.0, 0.0};        // unit vector, made orthonormal with v_axis
  Vec3 v_axis{0.0, 1.0, 0.0};        // unit vector
  double particle_mass = 1e-3;       // kg per particle, > 0; ignored if areal_density > 0
  double areal_density = 0.0;        // kg/m^2; if > 0, particle mass = rho * w * h / (nx * ny)
  Material material{{1000.0, 0.1}, {1000.0, 0.1}, {1000.0, 0.1}};
  // A fabric in physical units: if set, it gives the particle mass (a cell of fabric; mass and
  // areal_density above are then unused), the structural and shear springs and lattice bending
  // (see make_cloth_model), and no flex springs; except that the spring types marked in
  // `overrides` take material's per-spring values instead (flex springs then act beside the
  // bending).
  std::optional<Fabric> fabric;
  struct SpringOverrides {
    bool structural = false, shear = false, flex = false;
  } overrides;
  ExternalForces forces{};
  PinPreset pins = PinPreset::none;
  std::vector<EdgePin> edge_pins;  // pinned after the preset's pins (a particle in both: the edge's)
  // Contact between the cloth's surface and itself or other cloths keeps features this far apart
  // (m); unset, kThicknessPerSpacing times the smaller lattice spacing.
  std::optional<double> thickness;
  bool self_collision = true;
  std::optional<ClothShape> shape;  // unset: the whole rectangular lattice
};

// The default thickness and the largest one, as fractions of the smaller lattice spacing. At rest
// the nearest features that share no particle are a cell's corner and its far diagonal, 1/sqrt(2)
// spacings apart (a square cell); a thickness of at most half a spacing leaves the cloth 30 %
// of in-plane compression before it touches itself within a cell.
constexpr double kThicknessPerSpacing = 0.25;
constexpr double kMostThicknessPerSpacing = 0.5;

// The spec with nx and ny worked out from particles_per_metre when that is set (and then
// particles_per_metre = 0), unchanged otherwise. The simulation stores resolved specs.
ClothSpec resolve_lattice(const ClothSpec& spec);

// Empty if valid, otherwise a readable reason. max_particles <= 0 means no limit.
std::string validate(const ClothSpec& spec, long max_particles = 0);

// The six spring families, in the order the force kernel visits them. Family f joins particle
// (i, j) to (i + di, j + dj); every spring of a family has the same rest length because the
// lattice starts flat and regular.
enum class SpringType { structural, shear, flex };
struct SpringFamily {
  int di = 0;
  int dj = 0;
  SpringType type = SpringType::structural;
  double rest_length = 0.0;  // L0, m
  double stiffness = 0.0;    // k, N/m
  double damping = 0.0;      // c, N*s/m
  // Buckling (a fabric's structural springs, Fabric::buckling; buckling.hpp): once compressed
  // past y* = 1 - L / L0 = buckling_onset, the spring pushes with b phi(y) instead of k (L0 - L),
  // b = B w / L0^2 for the strip of width w and bending rigidity B that it stands for.
  double buckling_load = 0.0;   // b, N (0: linear in compression too)
  double buckling_onset = 1.0;  // y*, where k L0 y* = b phi(y*) (1: it never buckles)
  bool buckles() const { return buckling_onset < 1.0; }
};
constexpr int kSpringFamilies = 6;

// Lattice bending along one direction (Volino and Magnenat-Thalmann 2006, "Simple linear bending
// stiffness in particle systems", on the lattice's lines): every three consecutive particles
// p0 = (i, j), p1 = (i + di, j + dj), p2 = (i + 2 di, j + 2 dj) store
//   E = 1/2 K |D|^2,  D = x_p2 - 2 x_p1 + x_p0,
// and feel the force -K D (p0 and p2) and +2 K D (p1), plus the damping -c dD/dt likewise. On a
// line of spacing s bent to a curvature kappa, |D| = s^2 kappa to second order in s kappa, so
// K = B w / s^3 (w the width of cloth a line stands for) stores B kappa^2 / 2 per unit area.
// The force is linear in the positions: no rest angle, no square root, constant Jacobian.
struct BendingFamily {
  int di = 0;
  int dj = 0;
  double stiffness = 0.0;  // K, N/m (0: none)
  double damping = 0.0;    // c, N*s/m
};

// What of the lattice a cut cloth keeps (ClothSpec::shape): 0/1 per lattice particle
// p = j nx + i and per cell (i < nx-1, j < ny-1, the cell whose lowest corner is p).
struct LatticeCut {
  std::vector<double> particle;  // present particles: those of a kept cell
  std::vector<double> cell;      // kept cells
  std::vector<int> vertices;     // the present particles, increasing
  std::vector<int> absent;       // the others, increasing
  bool present(int p) const { return particle[p] != 0.0; }
  bool kept_cell(int i, int j, int nx) const { return cell[j * nx + i] != 0.0; }
};

// How much cloth each element and particle of a lattice stands for, as a fraction of an inner
// one's; each array holds one entry per lattice particle p = j nx + i, for the element that
// starts there (0: none; a wind triangle weighs as its cell, LatticeCut::cell). The force
// kernel multiplies each element's force by its weight, and each particle's force by
// 1 / share (its mass is share * ClothModel::mass).
// - Tiles (the seed's model): every particle is a whole tile, every
//   element whole; a cut keeps a structural spring if a kept cell has it as an edge, a shear
//   spring or wind triangle if its cell is kept, a flex spring or bending triple if both
//   structural springs it spans are kept.
// - Lumped (a fabric's lattice, ClothModel::lumped): each kept cell gives a quarter of its
//   mass to each of its corners, and an element along a lattice line stands for the strip of
//   half a spacing on either side that kept cells fill: a structural spring weighs half per
//   kept cell beside it, a flex spring or bending triple half per side on which both cells it
//   crosses are kept. A boundary particle of a rectangle has share 1/2 (a corner 1/4), and its
//   springs along the boundary weigh 1/2.
struct LatticeWeights {
  std::array<std::vector<double>, kSpringFamilies> spring;  // by family
  std::array<std::vector<double>, 2> bending;               // triples along u, v
  std::vector<double> share;                                // m_p / m: 0 for an absent particle
  std::vector<double> inverse_share;                        // m / m_p, 0 for an absent particle
};

// The constant part of a cloth that a step reads: topology, rest lengths, mass, stiffness and
// forces. Rebuilt (cheaply) whenever a parameter changes.
struct ClothModel {
  int nx = 0;
  int ny = 0;
  double mass = 0.0;    // m, kg: of every particle (tiles) or of an inner one (lumped)
  double cell_u = 0.0;  // lattice spacing along u, m
  double cell_v = 0.0;  // lattice spacing along v, m
  std::array<SpringFamily, kSpringFamilies> springs{};  // a family of zero k and c: none
  std::array<BendingFamily, 2> bending{{{1, 0}, {0, 1}}};  // along u, along v
  ExternalForces forces{};
  // The force kernel leaves out the passes of terms that add nothing (wind of zero coefficient,
  // the damping of undamped springs). Turned off only to measure what that saves (drape bench
  // skip); the forces are the same either way.
  bool skip_inactive_terms = true;
  double thickness = 0.0;  // m, resolved from the spec
  bool self_collision = true;
  std::shared_ptr<const LatticeCut> cut;  // of a cut cloth; null: the whole lattice
  // A fabric's lattice (validate refuses one of fewer than 2 x 2 particles): masses lumped from
  // the cells, boundary elements weighted by the strip they stand for (LatticeWeights).
  // Otherwise every particle and element is a whole tile, as in the seed's model.
  bool lumped = false;
  // Of a cut or lumped cloth (null: every weight and share is 1). The kernel reads a cut cloth's
  // weights and shares; a whole lumped cloth's elements weigh 1 but on its boundary lines, where
  // the kernel halves them row by row, and its shares follow two row patterns
  // (KernelScratch::lumped_row).
  std::shared_ptr<const LatticeWeights> weights;

  int particle_count() const { return nx * ny; }  // lattice particles, present or not
  int present_count() const { return cut ? static_cast<int>(cut->vertices.size()) : nx * ny; }
  bool present(int p) const { return !cut || cut->present(p); }
  bool kept_cell(int i, int j) const { return !cut || cut->kept_cell(i, j, nx); }
  int index(int i, int j) const { return j * nx + i; }
  double share(int p) const { return weights ? weights->share[p] : 1.0; }
  double particle_mass(int p) const { return mass * share(p); }  // kg
  double spring_weight(int family, int p) const { return weights ? weights->spring[family][p] : 1.0; }
  double bending_weight(int family, int p) const { return weights ? weights->bending[family][p] : 1.0; }
};

ClothModel make_cloth_model(const ClothSpec& spec);

// The model without its cut and weights (cut and weights null; lumped set): the lattice, springs,
// bending, mass, forces and surface, for callers that need only those, without building the
// per-particle arrays of make_cloth_model.
ClothModel make_cloth_mechanics(const ClothSpec& spec);

// Replaces the stiffness and damping of each family from a material.
void apply_material(ClothModel& model, const Material& material);

// Initial positions (n x 3) of the flat lattice described by spec.
Field3 initial_positions(const ClothSpec& spec);

// Particles of a pin preset, in increasing index order (of a cut cloth: among its present ones).
std::vector<int> pin_preset_particles(PinPreset preset, const ClothModel& model);
// The particles of a lattice edge (of a cut cloth: its outline's side; see LatticeEdge), in
// increasing index order.
std::vector<int> edge_particles(LatticeEdge edge, const ClothModel& model);

}  // namespace drape
