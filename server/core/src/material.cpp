#include "drape/core/material.hpp"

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

std::string check(const SpringCoefficients& s, const char* name) {
  std::ostringstream out;
  if (!std::isfinite(s.stiffness) || s.stiffness <= 0.0 || s.stiffness > 1e9) {
    out << name << " stiffness must be a finite number in (0, 1e9] N/m, got " << s.stiffness;
  } else if (!std::isfinite(s.damping) || s.damping < 0.0 || s.damping > 1e6) {
    out << name << " damping must be a finite number in [0, 1e6] N*s/m, got " << s.damping;
  }
  return out.str();
}

}  // namespace

const std::vector<std::string>& material_preset_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const auto& preset : kPresets) out.emplace_back(preset.name);
    return out;
  }();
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

}  // namespace drape
