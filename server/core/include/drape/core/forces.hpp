#pragma once
// External forces acting on every particle of a cloth.

#include <optional>
#include <string>
#include <string_view>

#include "drape/core/types.hpp"

namespace drape {

enum class WindModel {
  none,         // no wind pass at all
  viscous,      // per particle: F = c_w (u - v)                       (c_w in N*s/m)
  aerodynamic,  // per triangle: F = c_a A ((u - v_tri) . n) n, shared by its 3 vertices
                //   (c_a in N*s/m^3 = kg/(m^2 s), A = triangle area in m^2, n = unit normal)
};

std::string_view wind_model_name(WindModel model);
std::optional<WindModel> parse_wind_model(std::string_view name);

struct Wind {
  WindModel model = WindModel::none;
  Vec3 velocity = Vec3::Zero();  // u, air velocity, m/s
  double coefficient = 0.0;      // c_w (N*s/m) or c_a (N*s/m^3), >= 0
};

struct ExternalForces {
  Vec3 gravity{0.0, -9.8, 0.0};  // g, m/s^2
  double damping = 0.0;          // c_d, global damping F = -c_d v, N*s/m, >= 0
  Wind wind{};
};

// Empty if valid, otherwise a readable reason.
std::string validate(const ExternalForces& forces);

}  // namespace drape
