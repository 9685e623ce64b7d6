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

}  // namespace drape
