#include "drape/core/forces.hpp"

#include <sstream>

#include "names.hpp"

namespace drape {

namespace {
constexpr detail::Named<WindModel> kWindModels[] = {
    {WindModel::none, "none"},
    {WindModel::viscous, "viscous"},
    {WindModel::aerodynamic, "aerodynamic"},
};
}  // namespace

std::string_view wind_model_name(WindModel model) { return detail::name_of(kWindModels, model); }

std::optional<WindModel> parse_wind_model(std::string_view name) { return detail::value_of(kWindModels, name); }

std::string validate(const ExternalForces& forces) {
  std::ostringstream out;
  if (!forces.gravity.allFinite() || forces.gravity.norm() > 1e4) {
    out << "gravity must be finite with magnitude at most 1e4 m/s^2";
  } else if (!std::isfinite(forces.damping) || forces.damping < 0.0 || forces.damping > 1e6) {
    out << "damping must be a finite number in [0, 1e6] N*s/m, got " << forces.damping;
  } else if (!forces.wind.velocity.allFinite() || forces.wind.velocity.norm() > 1e4) {
    out << "wind velocity must be finite with magnitude at most 1e4 m/s";
  } else if (!std::isfinite(forces.wind.coefficient) || forces.wind.coefficient < 0.0 ||
             forces.wind.coefficient > 1e6) {
    out << "wind coefficient must be a finite number in [0, 1e6], got " << forces.wind.coefficient;
  }
  return out.str();
}

}  // namespace drape
