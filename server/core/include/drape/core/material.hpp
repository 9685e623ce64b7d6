#pragma once
// Spring materials: stiffness and damping of the three spring types of the cloth lattice.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace drape {

// One spring type: Hooke's law with damping along the spring,
//   f = (k (L - L0) + c (dv . n)) n      on the first particle, -f on the second,
// where n is the unit vector from the first to the second particle.
struct SpringCoefficients {
  double stiffness = 0.0;  // k, N/m, > 0
  double damping = 0.0;    // c, N*s/m, >= 0
};

struct Material {
  SpringCoefficients structural{};  // (i,j)-(i+1,j), (i,j)-(i,j+1)
  SpringCoefficients shear{};       // (i,j)-(i+1,j+1), (i+1,j)-(i,j+1)
  SpringCoefficients flex{};        // (i,j)-(i+2,j), (i,j)-(i,j+2)
};

// The named presets, in a fixed order: canvas, silk, knit, rubber.
const std::vector<std::string>& material_preset_names();

// The preset of that name, or nothing for an unknown name. Values are tuned for the default
// particle mass of 1e-3 kg and lattice spacing of about 1-2 cm (see the README's table).
std::optional<Material> material_preset(std::string_view name);

// Empty if valid, otherwise a readable reason.
std::string validate(const Material& material);

// A fabric in physical units, which make_cloth_model maps onto the lattice so that the cloth's
// behaviour does not depend on its resolution (the README's "Fabric in physical units" derives
// the mapping). Linearised about the flat rest state, the sheet stores per unit area
//   W = 1/2 (C_uu e_uu^2 + C_vv e_vv^2 + 2 G e_uu e_vv + 4 G e_uv^2) + 1/2 (B_u k_u^2 + B_v k_v^2)
// with e the membrane strain, k_u, k_v the curvatures along u and v; C_uu = stretch_u,
// C_vv = stretch_v, G = shear (a lattice of springs couples e_uu and e_vv by exactly its shear
// stiffness), B_u = bending_u, B_v = bending_v. The damping values are the viscous
// counterparts: stress += eta d(strain)/dt, moment += beta d(curvature)/dt.
struct Fabric {
  double density = 0.2;           // rho, kg/m^2
  double stretch_u = 1000.0;      // C_uu, N/m (warp)
  double stretch_v = 1000.0;      // C_vv, N/m (weft)
  double shear = 10.0;            // G, N/m
  double bending_u = 1e-5;        // B_u, N*m (bending about an axis along v: the u lines curve)
  double bending_v = 1e-5;        // B_v, N*m
  double stretch_damping = 0.01;  // eta of C_uu and C_vv, N*s/m
  double shear_damping = 0.0;     // eta of G, N*s/m
  double bending_damping = 0.0;   // beta of B_u and B_v, N*m*s
  // Compressed structural springs buckle: past a cell's buckling load they give way along the
  // circular-arc curve of a strip of this bending rigidity (SpringFamily::buckling_load) instead
  // of resisting as hard as in tension. Every preset buckles.
  bool buckling = true;
};

// The named fabrics, in a fixed order: the seed's four characters in physical units (canvas,
// silk, knit, rubber), then fabrics measured by Wang, Ramamoorthi and O'Brien 2011 (denim,
// cotton, polyester, jersey, rib_knit, light_polyester).
const std::vector<std::string>& fabric_preset_names();
// The fabric of that name, or nothing for an unknown name.
std::optional<Fabric> fabric_preset(std::string_view name);
// Where a preset's values come from (one line), or "" for an unknown name.
std::string_view fabric_preset_source(std::string_view name);

// Empty if valid, otherwise a readable reason naming the field (fabric.<name>). cell_u and
// cell_v are the lattice's spacings (m): the shear springs also carry stretch, G cell_u^2 /
// cell_v^2 of C_uu, so stretch_u must exceed that (and likewise for v and the damping).
std::string validate(const Fabric& fabric, double cell_u, double cell_v);

}  // namespace drape
