#include "drape/core/cloth.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "buckling.hpp"
#include "names.hpp"
#include "shape.hpp"

namespace drape {
namespace {

constexpr int kMaxSide = 4096;

// Orthonormal in-plane axes (u, v') with v' = v - (v . u) u, normalised.
std::pair<Vec3, Vec3> plane_axes(const ClothSpec& spec) {
  const Vec3 u = spec.u_axis.normalized();
  const Vec3 v = (spec.v_axis - spec.v_axis.dot(u) * u).normalized();
  return {u, v};
}

// The smaller of the lattice's spacings (a chain's one spacing), m.
double smallest_spacing(const ClothSpec& spec) {
  const double u = spec.width / std::max(1, spec.nx - 1);
  const double v = spec.height / std::max(1, spec.ny - 1);
  if (spec.nx < 2) return v;
  if (spec.ny < 2) return u;
  return std::min(u, v);
}

constexpr detail::Named<PinPreset> kPinPresets[] = {
    {PinPreset::none, "none"},
    {PinPreset::top_corners, "top_corners"},
    {PinPreset::top_edge, "top_edge"},
    {PinPreset::nail, "nail"},
};
}  // namespace

constexpr detail::Named<LatticeEdge> kEdges[] = {
    {LatticeEdge::left, "left"},
    {LatticeEdge::right, "right"},
    {LatticeEdge::bottom, "bottom"},
    {LatticeEdge::top, "top"},
};
std::string_view lattice_edge_name(LatticeEdge edge) { return detail::name_of(kEdges, edge); }
std::optional<LatticeEdge> parse_lattice_edge(std::string_view name) { return detail::value_of(kEdges, name); }

std::vector<int> edge_particles(LatticeEdge edge, const ClothModel& m) {
  // Along each row (left, right) or column (bottom, top), the first or last present particle.
  const bool rows = edge == LatticeEdge::left || edge == LatticeEdge::right;
  const bool last = edge == LatticeEdge::right || edge == LatticeEdge::top;
  const int lines = rows ? m.ny : m.nx, length = rows ? m.nx : m.ny;
  std::vector<int> out;
  for (int line = 0; line < lines; ++line) {
    for (int step = 0; step < length; ++step) {
      const int along = last ? length - 1 - step : step;
      const int p = rows ? m.index(along, line) : m.index(line, along);
      if (m.present(p)) {
        out.push_back(p);
        break;
      }
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string_view pin_preset_name(PinPreset preset) { return detail::name_of(kPinPresets, preset); }

std::optional<PinPreset> parse_pin_preset(std::string_view name) { return detail::value_of(kPinPresets, name); }

ClothSpec resolve_lattice(const ClothSpec& spec) {
  if (!(spec.particles_per_metre > 0.0)) return spec;
  ClothSpec out = spec;
  const auto count = [&](double size) {
    const double n = std::round(size * spec.particles_per_metre) + 1.0;
    return static_cast<int>(std::clamp(n, 1.0, static_cast<double>(kMaxSide + 1)));
  };
  out.nx = count(spec.width);
  out.ny = count(spec.height);
  out.particles_per_metre = 0.0;
  return out;
}

std::string validate(const ClothSpec& unresolved, long max_particles) {
  std::ostringstream out;
  if (!(std::isfinite(unresolved.particles_per_metre) && unresolved.particles_per_metre >= 0.0 &&
        unresolved.particles_per_metre <= 1e4)) {
    return "particles_per_metre must be a finite number in [0, 1e4] 1/m";
  }
  const ClothSpec spec = resolve_lattice(unresolved);
  const auto positive = [](double x, double hi) { return std::isfinite(x) && x > 0.0 && x <= hi; };
  if (!positive(spec.width, 1e4) || !positive(spec.height, 1e4)) {
    out << "width and height must be finite numbers in (0, 1e4] m";
  } else if (spec.nx < 1 || spec.ny < 1 || spec.nx > kMaxSide || spec.ny > kMaxSide || spec.nx * spec.ny < 2) {
    out << "nx and ny must be whole numbers in [1, " << kMaxSide << "] with at least 2 particles, got " << spec.nx
        << " x " << spec.ny;
  } else if (max_particles > 0 && static_cast<long>(spec.nx) * spec.ny > max_particles) {
    out << "cloth of " << spec.nx << " x " << spec.ny << " = " << static_cast<long>(spec.nx) * spec.ny
        << " particles is over the limit of " << max_particles;
  } else if (!spec.origin.allFinite() || spec.origin.norm() > 1e6) {
    out << "origin must be finite and within 1e6 m";
  } else if (!spec.u_axis.allFinite() || !spec.v_axis.allFinite() || spec.u_axis.norm() < 1e-9 ||
             spec.v_axis.norm() < 1e-9 || spec.u_axis.normalized().cross(spec.v_axis.normalized()).norm() < 1e-6) {
    out << "u_axis and v_axis must be finite, non-zero and not parallel";
  } else if (spec.areal_density != 0.0 && !positive(spec.areal_density, 1e6)) {
    out << "areal_density must be a finite number in (0, 1e6] kg/m^2 (or 0 to use particle_mass)";
  } else if (spec.areal_density == 0.0 && !positive(spec.particle_mass, 1e6)) {
    out << "particle_mass must be a finite number in (0, 1e6] kg, got " << spec.particle_mass;
  } else if (spec.thickness && !(std::isfinite(*spec.thickness) && *spec.thickness > 0.0 &&
                                 *spec.thickness <= kMostThicknessPerSpacing * smallest_spacing(spec))) {
    out << "thickness must be a finite number in (0, " << kMostThicknessPerSpacing * smallest_spacing(spec)
        << "] m (half the lattice spacing), got " << *spec.thickness;
  } else if (auto edge = std::find_if(spec.edge_pins.begin(), spec.edge_pins.end(),
                                      [](const EdgePin& e) {
                                        return !e.angular_velocity.allFinite() || e.angular_velocity.norm() > 1e4;
                                      });
             edge != spec.edge_pins.end()) {
    out << "edge_pins[" << edge - spec.edge_pins.begin()
        << "].angular_velocity must be finite with magnitude at most 1e4 rad/s";
  } else if (auto turn = std::find_if(spec.edge_pins.begin(), spec.edge_pins.end(),
                                      [](const EdgePin& e) { return !(std::isfinite(e.angle) && e.angle >= 0.0); });
             turn != spec.edge_pins.end()) {
    out << "edge_pins[" << turn - spec.edge_pins.begin() << "].angle must be a finite number >= 0 rad";
  } else if (spec.fabric && (spec.nx < 2 || spec.ny < 2)) {
    out << "a fabric needs a lattice of at least 2 x 2 particles, got " << spec.nx << " x " << spec.ny;
  } else if (auto fabric = spec.fabric ? validate(*spec.fabric, spec.width / (spec.nx - 1), spec.height / (spec.ny - 1))
                                       : std::string();
             !fabric.empty()) {
    out << fabric;
  } else if (spec.shape && (spec.nx < 2 || spec.ny < 2)) {
    out << "shape: a cut cloth needs a lattice of at least 2 x 2 particles, got " << spec.nx << " x " << spec.ny;
  } else if (auto shape = spec.shape ? detail::validate_shape(*spec.shape, spec.width, spec.height) : std::string();
             !shape.empty()) {
    out << shape;
  } else if (auto cut = spec.shape ? detail::validate_cut(*spec.shape, spec.nx, spec.ny, spec.width / (spec.nx - 1),
                                                          spec.height / (spec.ny - 1))
                                   : std::string();
             !cut.empty()) {
    out << cut;
  } else if (auto material = validate(spec.material); !material.empty()) {
    out << material;
  } else if (auto forces = validate(spec.forces); !forces.empty()) {
    out << forces;
  }
  return out.str();
}

void apply_material(ClothModel& model, const Material& material) {
  for (SpringFamily& family : model.springs) {
    const SpringCoefficients& s = family.type == SpringType::structural ? material.structural
                                  : family.type == SpringType::shear    ? material.shear
                                                                        : material.flex;
    family.stiffness = s.stiffness;
    family.damping = s.damping;
  }
}

// The fabric's lattice (see Fabric and the README's derivation). A cell of s_u x s_v (area
// A = s_u s_v, diagonal d) holds one structural spring of each direction and two shear springs;
// a spring of stiffness k along the unit direction a, of rest length L, stores
// 1/2 k L^2 (a . e a)^2 under a uniform strain e. Summed over the cell and divided by A:
//   C_uu = k_u s_u / s_v + 2 k_s s_u^3 / (s_v d^2),  C_vv likewise,
//   G    = 2 k_s s_u s_v / d^2                       (the e_uv and e_uu e_vv terms alike),
// so k_s = G d^2 / (2 s_u s_v), and the shear springs carry G s_u^2 / s_v^2 of C_uu:
//   k_u = (C_uu - G s_u^2 / s_v^2) s_v / s_u,   k_v = (C_vv - G s_v^2 / s_u^2) s_u / s_v.
// Damping maps as stiffness does (the forces are linear in the strain rate alike). A line along u
// stands for a strip s_v wide: K_u = B_u s_v / s_u^3, K_v = B_v s_u / s_v^3 (BendingFamily).
// The cells are the fabric (LatticeWeights, lumped): an inner particle has the mass of a cell,
// m = rho s_u s_v, a boundary one half or a quarter of it, and a line along the boundary stands
// for a strip half a spacing wide, so that load and stiffness agree everywhere and a cloth of
// nx x ny particles is (nx - 1) s_u x (ny - 1) s_v of fabric, its outline (validate refuses a
// fabric of fewer than 2 x 2 particles, which would have no cells).
// Buckling: a structural spring along u stands for a strip s_v wide and s_u long of rigidity B_u,
// so b = B_u s_v / s_u^2 (and b = B_v s_u / s_v^2 along v).
namespace {
void apply_fabric(ClothModel& m, const ClothSpec& spec) {
  const Fabric& f = *spec.fabric;
  const double su = m.cell_u, sv = m.cell_v, d2 = su * su + sv * sv;
  const double to_shear = d2 / (2.0 * su * sv);
  const double u_share = su * su / (sv * sv), v_share = sv * sv / (su * su);
  for (SpringFamily& family : m.springs) {
    const bool along_u = family.dj == 0;
    switch (family.type) {
      case SpringType::structural:
        if (spec.overrides.structural) break;
        family.stiffness = along_u ? (f.stretch_u - f.shear * u_share) * sv / su : (f.stretch_v - f.shear * v_share) * su / sv;
        family.damping = along_u ? (f.stretch_damping - f.shear_damping * u_share) * sv / su
                                 : (f.stretch_damping - f.shear_damping * v_share) * su / sv;
        if (f.buckling) {
          family.buckling_load = along_u ? f.bending_u * sv / (su * su) : f.bending_v * su / (sv * sv);
          family.buckling_onset = detail::buckling_onset(family.stiffness, family.rest_length, family.buckling_load);
        }
        break;
      case SpringType::shear:
        if (spec.overrides.shear) break;
        family.stiffness = f.shear * to_shear;
        family.damping = f.shear_damping * to_shear;
        break;
      case SpringType::flex:
        if (spec.overrides.flex) break;
        family.stiffness = family.damping = 0.0;
        break;
    }
  }
  m.bending[0].stiffness = f.bending_u * sv / (su * su * su);
  m.bending[0].damping = f.bending_damping * sv / (su * su * su);
  m.bending[1].stiffness = f.bending_v * su / (sv * sv * sv);
  m.bending[1].damping = f.bending_damping * su / (sv * sv * sv);
  m.mass = f.density * m.cell_u * m.cell_v;
}
}  // namespace

ClothModel make_cloth_mechanics(const ClothSpec& unresolved) {
  const ClothSpec spec = resolve_lattice(unresolved);
  ClothModel m;
  m.nx = spec.nx;
  m.ny = spec.ny;
  // A single row or column is a chain; its other spacing is unused but kept finite.
  m.cell_u = spec.nx > 1 ? spec.width / (spec.nx - 1) : spec.width;
  m.cell_v = spec.ny > 1 ? spec.height / (spec.ny - 1) : spec.height;
  m.mass = spec.areal_density > 0.0 ? spec.areal_density * spec.width * spec.height / (spec.nx * spec.ny)
                                    : spec.particle_mass;
  const double diagonal = std::hypot(m.cell_u, m.cell_v);
  m.springs = {{
      {1, 0, SpringType::structural, m.cell_u},
      {0, 1, SpringType::structural, m.cell_v},
      {1, 1, SpringType::shear, diagonal},
      {-1, 1, SpringType::shear, diagonal},
      {2, 0, SpringType::flex, 2.0 * m.cell_u},
      {0, 2, SpringType::flex, 2.0 * m.cell_v},
  }};
  apply_material(m, spec.material);
  if (spec.fabric) apply_fabric(m, spec);
  m.forces = spec.forces;
  m.thickness = spec.thickness ? *spec.thickness : kThicknessPerSpacing * smallest_spacing(spec);
  m.self_collision = spec.self_collision;
  m.lumped = spec.fabric.has_value();
  return m;
}

ClothModel make_cloth_model(const ClothSpec& spec) {
  ClothModel m = make_cloth_mechanics(spec);
  if (spec.shape) m.cut = detail::cut_lattice(*spec.shape, m.nx, m.ny, m.cell_u, m.cell_v);
  if (m.cut || m.lumped) m.weights = detail::lattice_weights(m.cut.get(), m.nx, m.ny, m.lumped);
  return m;
}

Field3 initial_positions(const ClothSpec& unresolved) {
  const ClothSpec spec = resolve_lattice(unresolved);
  const auto [u, v] = plane_axes(spec);
  const ClothModel m = make_cloth_mechanics(spec);  // every lattice particle has a place, present or not
  Field3 x(static_cast<Eigen::Index>(spec.nx) * spec.ny, 3);
  for (int j = 0; j < spec.ny; ++j) {
    for (int i = 0; i < spec.nx; ++i) {
      const Vec3 p = spec.origin + (m.cell_u * i) * u + (m.cell_v * j) * v;
      x.row(j * spec.nx + i) = p.transpose().array();
    }
  }
  return x;
}

std::vector<int> pin_preset_particles(PinPreset preset, const ClothModel& m) {
  if (preset == PinPreset::none) return {};
  // The top row: the last that holds a present particle, and its present particles.
  std::vector<int> row;
  for (int j = m.ny - 1; j >= 0 && row.empty(); --j) {
    for (int i = 0; i < m.nx; ++i) {
      if (m.present(m.index(i, j))) row.push_back(m.index(i, j));
    }
  }
  switch (preset) {
    case PinPreset::none:
      return {};
    case PinPreset::top_corners:
      return row.size() > 1 ? std::vector<int>{row.front(), row.back()} : row;
    case PinPreset::nail: {
      // The present particle nearest the lattice's middle column (nx - 1) / 2, the lower on a tie.
      const int middle = (m.nx - 1) / 2;
      const auto distance = [&](int p) { return std::abs(p % m.nx - middle); };
      return {*std::min_element(row.begin(), row.end(), [&](int a, int b) { return distance(a) < distance(b); })};
    }
    case PinPreset::top_edge:
      return row;
  }
  return {};
}

}  // namespace drape
