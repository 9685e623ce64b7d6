#include "drape/core/material.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace drape {
namespace {

struct NamedMaterial {
  const char* name;
  Material material;
};

// Structural : shear : flex stiffness (N/m) and damping (N*s/m) of each preset. With the default
// particle mass m = 1e-3 kg the critical damping of a structural spring, 2 sqrt(k m), is about
// 2.8 N*s/m for canvas, so the damping below is light (damping ratio 0.4 % to 4 %).
const NamedMaterial kPresets[] = {
    // canvas: stiff in all three, drapes in broad folds.
    {"canvas", {{2000.0, 0.10}, {1500.0, 0.10}, {400.0, 0.05}}},
    // silk: stiff in stretch, soft in shear and very soft in bending: drapes in fine folds.
    {"silk", {{1200.0, 0.04}, {150.0, 0.02}, {2.0, 0.002}}},
    // knit / fleece: stretchy in every direction.
    {"knit", {{120.0, 0.03}, {60.0, 0.02}, {15.0, 0.01}}},
    // rubber: very elastic, stretches and springs back with little damping.
    {"rubber", {{300.0, 0.002}, {300.0, 0.002}, {60.0, 0.001}}},
};

// The fabrics. Damping was not measured: every preset has a viscous stretch and shear damping of
// kRelaxation times its stiffness (a relaxation time that damps the lattice's fastest modes by a
// few percent to a fifth of critical and leaves the fabric's slow motion to air and contact),
// and no bending damping.
constexpr double kRelaxation = 1e-5;  // s

struct NamedFabric {
  const char* name;
  const char* source;
  double density, stretch_u, stretch_v, shear, bending_u, bending_v;  // kg/m^2, N/m, N/m, N/m, N*m, N*m
  double relaxation = kRelaxation;                                    // s
};

// The measured ones are the data files of Wang, Ramamoorthi and O'Brien 2011 ("Data-driven
// elastic models for cloth", ACM TOG 30(4)) as distributed with ARCSim: the density; C_uu, C_vv
// = c11, c22 of the first stretching sample (the least strain: Drape's model is linear); G =
// c33 / 4 (their energy is 1/2 (... + c33 e_uv^2), Drape's 1/2 (... + 4 G e_uv^2)); and B_v,
// B_u = the least-curvature bending samples at 0 and 90 degrees (a hinge along u curves the v
// lines). c12 has no counterpart: a spring lattice couples e_uu and e_vv by G.
const NamedFabric kFabrics[] = {
    // The seed's characters, chosen to differ as the seed's per-spring presets do: canvas heavy and
    // stiff (bending length (B / rho g)^(1/3) = 4.4 cm), silk light and limp (1.3 cm), knit
    // stretchy (a metre hung from its top edge lengthens by 1.6 % under its own weight), rubber isotropic (E t = 1000 N/m,
    // Poisson's ratio 1/3, the one a spring lattice has; B = E t^3 / 12 (1 - nu^2) for t = 0.5 mm)
    // and barely damped.
    {"canvas", "Drape's own: the seed's canvas character in physical units", 0.35, 3000.0, 3000.0, 300.0, 3e-4, 3e-4},
    {"silk", "Drape's own: the seed's silk character in physical units", 0.05, 600.0, 600.0, 2.0, 1e-6, 1e-6},
    {"knit", "Drape's own: the seed's knit character in physical units", 0.2, 40.0, 60.0, 10.0, 2e-5, 2e-5},
    {"rubber", "Drape's own: a 0.5 mm rubber sheet (E = 2 MPa, nu = 1/3)", 0.5, 1125.0, 1125.0, 375.0, 2.3e-5,
     2.3e-5, 1e-6},
    {"denim", "Wang et al. 2011, 11oz-black-denim (99% cotton, 1% spandex; jeans)", 0.324, 205.352005, 1013.88629,
     53.387184 / 4.0, 96.951576e-6, 64.196457e-6},
    {"cotton", "Wang et al. 2011, royal-target (65% cotton, 35% polyester; trousers)", 0.220, 2016.55456, 2034.97644,
     104.759674 / 4.0, 125.409805e-6, 125.409805e-6},
    {"polyester", "Wang et al. 2011, white-dots-on-blk (100% polyester; tablecloth)", 0.128, 2002.08618, 2027.48559,
     19.189022 / 4.0, 31.282822e-6, 51.713814e-6},
    {"jersey", "Wang et al. 2011, gray-interlock (60% cotton, 40% polyester; t-shirt)", 0.187, 16.593832, 34.477123,
     36.860302 / 4.0, 14.267624e-6, 23.191698e-6},
    {"rib_knit", "Wang et al. 2011, ivory-rib-knit (95% cotton, 5% spandex; underwear)", 0.276, 42.871021, 65.166023,
     83.175644 / 4.0, 32.243889e-6, 46.237591e-6},
    {"light_polyester", "Wang et al. 2011, tango-red-jet-set (100% polyester; jacket)", 0.113, 43.067627, 171.424835,
     14.314700 / 4.0, 20.345654e-6, 14.293814e-6},
};

const NamedFabric* find_fabric(std::string_view name) {
  for (const NamedFabric& f : kFabrics) {
    if (name == f.name) return &f;
  }
  return nullptr;
}

std::string check(const SpringCoefficients& s, const char* name) {
  std::ostringstream out;
  if (!std::isfinite(s.stiffness) || s.stiffness <= 0.0 || s.stiffness > 1e9) {
    out << name << " stiffness must be a finite number in (0, 1e9] N/m, got " << s.stiffness;
  } else if (!std::isfinite(s.damping) || s.damping < 0.0 || s.damping > 1e6) {
    out << name << " damping must be a finite number in [0, 1e6] N*s/m, got " << s.damping;
  }
  return out.str();
}

// The names of a table of named entries, in its order.
template <class Table>
std::vector<std::string> names_of(const Table& table) {
  std::vector<std::string> out;
  for (const auto& entry : table) out.emplace_back(entry.name);
  return out;
}

}  // namespace

const std::vector<std::string>& material_preset_names() {
  static const std::vector<std::string> names = names_of(kPresets);
  return names;
}

std::optional<Material> material_preset(std::string_view name) {
  for (const auto& preset : kPresets) {
    if (name == preset.name) return preset.material;
  }
  return std::nullopt;
}

std::string validate(const Material& material) {
  for (auto [coefficients, name] : {std::pair{&material.structural, "structural"}, std::pair{&material.shear, "shear"},
                                    std::pair{&material.flex, "flex"}}) {
    if (auto error = check(*coefficients, name); !error.empty()) return error;
  }
  return {};
}

const std::vector<std::string>& fabric_preset_names() {
  static const std::vector<std::string> names = names_of(kFabrics);
  return names;
}

std::optional<Fabric> fabric_preset(std::string_view name) {
  const NamedFabric* f = find_fabric(name);
  if (!f) return std::nullopt;
  Fabric out;
  out.density = f->density;
  out.stretch_u = f->stretch_u;
  out.stretch_v = f->stretch_v;
  out.shear = f->shear;
  out.bending_u = f->bending_u;
  out.bending_v = f->bending_v;
  out.stretch_damping = f->relaxation * std::min(f->stretch_u, f->stretch_v);
  out.shear_damping = f->relaxation * f->shear;
  out.bending_damping = 0.0;
  return out;
}

std::string_view fabric_preset_source(std::string_view name) {
  const NamedFabric* f = find_fabric(name);
  return f ? f->source : "";
}

std::string validate(const Fabric& f, double cell_u, double cell_v) {
  std::ostringstream out;
  const auto in = [](double x, double lo, double hi, bool open_lo) {
    return std::isfinite(x) && (open_lo ? x > lo : x >= lo) && x <= hi;
  };
  const double u_share = cell_u * cell_u / (cell_v * cell_v);  // of G in C_uu (see mapping)
  const double v_share = 1.0 / u_share;
  if (!in(f.density, 0.0, 1e3, true)) {
    out << "fabric.density must be a finite number in (0, 1000] kg/m^2, got " << f.density;
  } else if (!in(f.shear, 0.0, 1e9, true)) {
    out << "fabric.shear must be a finite number in (0, 1e9] N/m, got " << f.shear;
  } else if (!in(f.stretch_u, f.shear * u_share, 1e9, true)) {
    out << "fabric.stretch_u must be a finite number in (" << f.shear * u_share
        << ", 1e9] N/m (above the shear springs' share, shear * (s_u / s_v)^2 for cells of " << cell_u << " x "
        << cell_v << " m: cells closer to square lower it), got " << f.stretch_u;
  } else if (!in(f.stretch_v, f.shear * v_share, 1e9, true)) {
    out << "fabric.stretch_v must be a finite number in (" << f.shear * v_share
        << ", 1e9] N/m (above the shear springs' share, shear * (s_v / s_u)^2 for cells of " << cell_u << " x "
        << cell_v << " m: cells closer to square lower it), got " << f.stretch_v;
  } else if (!in(f.bending_u, 0.0, 1e3, true)) {
    out << "fabric.bending_u must be a finite number in (0, 1000] N*m, got " << f.bending_u;
  } else if (!in(f.bending_v, 0.0, 1e3, true)) {
    out << "fabric.bending_v must be a finite number in (0, 1000] N*m, got " << f.bending_v;
  } else if (!in(f.shear_damping, 0.0, 1e6, false)) {
    out << "fabric.shear_damping must be a finite number in [0, 1e6] N*s/m, got " << f.shear_damping;
  } else if (!in(f.stretch_damping, f.shear_damping * std::max(u_share, v_share), 1e6, false)) {
    out << "fabric.stretch_damping must be a finite number in [" << f.shear_damping * std::max(u_share, v_share)
        << ", 1e6] N*s/m (at least the shear damping's share at this lattice spacing), got " << f.stretch_damping;
  } else if (!in(f.bending_damping, 0.0, 1e3, false)) {
    out << "fabric.bending_damping must be a finite number in [0, 1000] N*m*s, got " << f.bending_damping;
  }
  return out.str();
}

}  // namespace drape
