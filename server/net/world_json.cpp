#include "world_json.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <tuple>
#include <utility>

#include "drape/core/material.hpp"
#include "surface.hpp"

namespace drape::protocol {
namespace {

Vec3 vec3_of(const json& v) { return Vec3(v[0].get<double>(), v[1].get<double>(), v[2].get<double>()); }

template <typename T>
void read(const json& fields, const char* name, T& out) {
  if (auto it = fields.find(name); it != fields.end()) out = it->get<T>();
}
void read_vec(const json& fields, const char* name, Vec3& out) {
  if (auto it = fields.find(name); it != fields.end()) out = vec3_of(*it);
}

// An explicit spring type: with a fabric, it overrides the fabric's mapping for that type.
void apply_spring(const json& fields, const char* name, SpringCoefficients& spring, bool& overridden,
                  ClothLabel& label) {
  const auto it = fields.find(name);
  if (it == fields.end()) return;
  read(*it, "stiffness", spring.stiffness);
  read(*it, "damping", spring.damping);
  overridden = true;
  label.material = "custom";
}

// A fabric's members by their protocol names.
constexpr std::pair<const char*, double Fabric::*> kFabricMembers[] = {
    {"density", &Fabric::density},
    {"stretch_u", &Fabric::stretch_u},
    {"stretch_v", &Fabric::stretch_v},
    {"shear", &Fabric::shear},
    {"bending_u", &Fabric::bending_u},
    {"bending_v", &Fabric::bending_v},
    {"stretch_damping", &Fabric::stretch_damping},
    {"shear_damping", &Fabric::shear_damping},
    {"bending_damping", &Fabric::bending_damping},
};

// A fabric (from its preset, if one is named, else from the cloth's current fabric) replaces the
// springs' overrides; its omitted fields keep the current fabric's values. The label keeps the
// preset's name while every member given equals the preset's.
void apply_fabric(const json& fields, ClothSpec& spec, ClothLabel& label) {
  const auto it = fields.find("fabric");
  if (it == fields.end()) return;
  Fabric f = spec.fabric.value_or(Fabric{});
  if (!spec.fabric) label.fabric = "custom";
  if (auto preset = it->find("preset"); preset != it->end()) {
    f = *fabric_preset(preset->get<std::string>());
    label.fabric = preset->get<std::string>();
  }
  for (const auto& [name, member] : kFabricMembers) {
    const auto value = it->find(name);
    if (value == it->end()) continue;
    if (value->get<double>() != f.*member) label.fabric = "custom";
    f.*member = value->get<double>();
  }
  if (const auto buckling = it->find("buckling"); buckling != it->end()) {
    if (buckling->get<bool>() != f.buckling) label.fabric = "custom";
    f.buckling = buckling->get<bool>();
  }
  // Damping as a relaxation time tau: each viscous value is tau times its stiffness (the
  // smaller stretch for the one stretch damping), unless the command gives that value itself.
  if (const auto relaxation = it->find("relaxation_time"); relaxation != it->end()) {
    const double tau = relaxation->get<double>();
    const std::tuple<const char*, double Fabric::*, double> dampings[] = {
        {"stretch_damping", &Fabric::stretch_damping, tau * std::min(f.stretch_u, f.stretch_v)},
        {"shear_damping", &Fabric::shear_damping, tau * f.shear},
        {"bending_damping", &Fabric::bending_damping, tau * std::min(f.bending_u, f.bending_v)}};
    for (const auto& [name, member, value] : dampings) {
      if (it->contains(name)) continue;
      if (value != f.*member) label.fabric = "custom";
      f.*member = value;
    }
  }
  spec.fabric = f;
  spec.overrides = {};
  label.material = "custom";
}

json fabric_json(const Fabric& f, const std::string& preset) {
  json out = json::object();
  for (const auto& [name, member] : kFabricMembers) out[name] = f.*member;
  out["buckling"] = f.buckling;
  if (preset != "custom") out["preset"] = preset;
  return out;
}

// The per-spring values the lattice uses (read-only): each family by direction, and bending.
json lattice_json(const ClothModel& m) {
  json out = json::object();
  const char* names[kSpringFamilies] = {"structural_u", "structural_v", "shear_uv", "shear_vu", "flex_u", "flex_v"};
  for (int f = 0; f < kSpringFamilies; ++f) {
    const SpringFamily& family = m.springs[f];
    out[names[f]] = {{"stiffness", family.stiffness}, {"damping", family.damping}};
    if (family.buckling_load > 0.0) {
      out[names[f]]["buckling_load"] = family.buckling_load;
      out[names[f]]["buckling_onset"] = family.buckling_onset;
    }
  }
  out["bending_u"] = {{"stiffness", m.bending[0].stiffness}, {"damping", m.bending[0].damping}};
  out["bending_v"] = {{"stiffness", m.bending[1].stiffness}, {"damping", m.bending[1].damping}};
  return out;
}

json spring_json(const SpringCoefficients& s) { return {{"stiffness", s.stiffness}, {"damping", s.damping}}; }

Eigen::Vector2d vec2_of(const json& v) { return {v[0].get<double>(), v[1].get<double>()}; }
json vec2_json(const Eigen::Vector2d& v) { return json::array({v.x(), v.y()}); }

// A checked cloth_shape object: the whole lattice (rectangle) or an outline with every member it
// gives (validate refuses those of another type).
std::optional<ClothShape> shape_of(const json& j) {
  const std::optional<ShapeKind> kind = parse_shape_kind(j["type"].get<std::string>());
  if (!kind) return std::nullopt;  // rectangle
  ClothShape s;
  s.kind = *kind;
  if (j.contains("center")) s.center = vec2_of(j["center"]);
  read(j, "radius", s.radius);
  if (j.contains("radii")) s.radii = vec2_of(j["radii"]);
  if (j.contains("points")) {
    for (const json& p : j["points"]) s.points.push_back(vec2_of(p));
  }
  return s;
}

json shape_json(const std::optional<ClothShape>& shape) {
  if (!shape) return {{"type", "rectangle"}};
  json out{{"type", std::string(shape_kind_name(shape->kind))}};
  if (shape->center) out["center"] = vec2_json(*shape->center);
  switch (shape->kind) {
    case ShapeKind::disc:
      out["radius"] = shape->radius;
      break;
    case ShapeKind::ellipse:
      out["radii"] = vec2_json(shape->radii);
      break;
    case ShapeKind::polygon:
      out["points"] = json::array();
      for (const Eigen::Vector2d& p : shape->points) out["points"].push_back(vec2_json(p));
      break;
  }
  return out;
}

}  // namespace

void new_cloth(const json& fields, ClothSpec& spec, ClothLabel& label) {
  spec = ClothSpec{};
  label = ClothLabel{};
  spec.material = *material_preset("canvas");
  const bool per_spring = !fields.contains("fabric") && !fields.contains("material") &&
                          (fields.contains("structural") || fields.contains("shear") || fields.contains("flex") ||
                           fields.contains("particle_mass"));
  if (!per_spring) {
    spec.fabric = fabric_preset("canvas");
    label.fabric = "canvas";
    label.material = "custom";
  }
  apply_cloth_fields(fields, spec, label);
  // A chain (one row or column) is no sheet: it takes the default fabric's place only if named.
  const ClothSpec lattice = resolve_lattice(spec);
  if (!fields.contains("fabric") && spec.fabric && (lattice.nx < 2 || lattice.ny < 2)) {
    spec.fabric.reset();
    label.material = fields.contains("material") ? label.material : "canvas";
    label.fabric = "custom";
  }
}

json vec_json(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

void apply_parameters(const json& fields, ClothSpec& spec, ClothLabel& label) {
  apply_fabric(fields, spec, label);
  apply_spring(fields, "structural", spec.material.structural, spec.overrides.structural, label);
  apply_spring(fields, "shear", spec.material.shear, spec.overrides.shear, label);
  apply_spring(fields, "flex", spec.material.flex, spec.overrides.flex, label);
  if (fields.contains("particle_mass")) {
    spec.particle_mass = fields["particle_mass"].get<double>();
    spec.areal_density = 0.0;
    // A fabric's mass is its density's: the particle_mass is an inner particle's, a cell of
    // s_u x s_v (make_cloth_model), unless the command's fabric gives its own density.
    if (spec.fabric && !(fields.contains("fabric") && fields["fabric"].contains("density"))) {
      const ClothModel lattice = make_cloth_mechanics(spec);  // only the spacings are needed
      spec.fabric->density = spec.particle_mass / (lattice.cell_u * lattice.cell_v);
    }
  }
  read_vec(fields, "gravity", spec.forces.gravity);
  read(fields, "damping", spec.forces.damping);
  if (auto it = fields.find("wind"); it != fields.end()) {
    if (it->contains("model")) spec.forces.wind.model = *parse_wind_model((*it)["model"].get<std::string>());
    read_vec(*it, "velocity", spec.forces.wind.velocity);
    read(*it, "coefficient", spec.forces.wind.coefficient);
  }
  if (auto it = fields.find("thickness"); it != fields.end()) spec.thickness = it->get<double>();
  read(fields, "self_collision", spec.self_collision);
}

void apply_material_preset(const std::string& name, ClothSpec& spec, ClothLabel& label) {
  spec.material = *material_preset(name);
  spec.fabric.reset();
  spec.overrides = {};
  label.material = name;
  label.fabric = "custom";
}

void apply_cloth_contact(const json& fields, ClothContact& contact) {
  read(fields, "enabled", contact.enabled);
  read(fields, "static_friction", contact.static_friction);
  read(fields, "kinetic_friction", contact.kinetic_friction);
}

json cloth_contact_json(const ClothContact& c) {
  return {{"enabled", c.enabled}, {"static_friction", c.static_friction}, {"kinetic_friction", c.kinetic_friction}};
}

void apply_cloth_fields(const json& fields, ClothSpec& spec, ClothLabel& label) {
  read(fields, "name", label.name);
  read(fields, "width", spec.width);
  read(fields, "height", spec.height);
  if (fields.contains("nx") || fields.contains("ny")) spec.particles_per_metre = 0.0;
  read(fields, "nx", spec.nx);
  read(fields, "ny", spec.ny);
  read(fields, "particles_per_metre", spec.particles_per_metre);
  read_vec(fields, "origin", spec.origin);
  read_vec(fields, "u_axis", spec.u_axis);
  read_vec(fields, "v_axis", spec.v_axis);
  if (auto it = fields.find("material"); it != fields.end()) apply_material_preset(it->get<std::string>(), spec, label);
  if (auto it = fields.find("shape"); it != fields.end()) spec.shape = shape_of(*it);
  if (auto it = fields.find("pins"); it != fields.end()) spec.pins = *parse_pin_preset(it->get<std::string>());
  if (auto it = fields.find("edge_pins"); it != fields.end()) {
    spec.edge_pins.clear();
    for (const json& e : *it) {
      EdgePin edge;
      edge.edge = *parse_lattice_edge(e["edge"].get<std::string>());
      read_vec(e, "angular_velocity", edge.angular_velocity);
      read(e, "angle", edge.angle);
      spec.edge_pins.push_back(edge);
    }
  }
  apply_parameters(fields, spec, label);
  read(fields, "areal_density", spec.areal_density);
  if (spec.fabric && fields.contains("areal_density") && !(fields.contains("fabric") && fields["fabric"].contains("density")))
    spec.fabric->density = spec.areal_density;
}

std::string shape_members_error(const json& fields) {
  const auto it = fields.find("shape");
  if (it == fields.end() || (*it)["type"] != "rectangle") return "";
  for (const char* member : {"center", "radius", "radii", "points"}) {
    if (it->contains(member)) return std::string("shape.") + member + ": a rectangle (the whole lattice) has none";
  }
  return "";
}

void apply_integrator(const json& fields, Stepping& stepping) {
  if (auto it = fields.find("method"); it != fields.end()) stepping.method = *parse_method(it->get<std::string>());
  read(fields, "dt", stepping.dt);
  read(fields, "auto_dt", stepping.auto_dt);
  if (auto it = fields.find("substeps"); it != fields.end()) stepping.substeps = it->is_string() ? 0 : it->get<int>();
  read(fields, "safety", stepping.safety);
  read(fields, "tolerance", stepping.tolerance);
  read(fields, "max_substeps", stepping.max_substeps);
  read(fields, "newton_tolerance", stepping.newton_tolerance);
  read(fields, "newton_iterations", stepping.newton_iterations);
  read(fields, "newton_must_converge", stepping.newton_must_converge);
  if (auto it = fields.find("linear_solver"); it != fields.end())
    stepping.linear_solver = *parse_linear_solver(it->get<std::string>());
  read(fields, "cg_tolerance", stepping.cg_tolerance);
}

void apply_obstacle_fields(const json& fields, Obstacle& obstacle) {
  if (auto it = fields.find("shape"); it != fields.end())
    obstacle.shape = *parse_obstacle_shape(it->get<std::string>());
  read_vec(fields, "center", obstacle.center);
  read_vec(fields, "velocity", obstacle.velocity);
  read_vec(fields, "angular_velocity", obstacle.angular_velocity);
  read(fields, "radius", obstacle.radius);
  read_vec(fields, "half_extents", obstacle.half_extents);
  read(fields, "half_height", obstacle.half_height);
  if (auto it = fields.find("orientation"); it != fields.end()) {
    const json& q = *it;
    obstacle.rotation =
        rotation_from_quaternion(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>());
  }
  if (auto it = fields.find("normal"); it != fields.end()) obstacle.normal = vec3_of(*it).normalized();
  read(fields, "static_friction", obstacle.contact.static_friction);
  read(fields, "kinetic_friction", obstacle.contact.kinetic_friction);
  read(fields, "restitution", obstacle.contact.restitution);
  read(fields, "relaxation", obstacle.contact.relaxation);
}

Mat3 rotation_from_quaternion(double x, double y, double z, double w) {
  // Unit quaternion q = (x, y, z, w); R = I + 2 w [v]x + 2 [v]x^2 with v = (x, y, z).
  const double s = 1.0 / std::sqrt(x * x + y * y + z * z + w * w);
  x *= s, y *= s, z *= s, w *= s;
  Mat3 r;
  r << 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),  //
      2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),   //
      2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y);
  return r;
}

std::array<double, 4> quaternion_from_rotation(const Mat3& r) {
  // Shepperd's method: divide by the largest of 4w^2, 4x^2, 4y^2, 4z^2 for accuracy.
  const double trace = r(0, 0) + r(1, 1) + r(2, 2);
  double x, y, z, w;
  if (trace > 0) {
    const double s = 2 * std::sqrt(1 + trace);
    w = s / 4, x = (r(2, 1) - r(1, 2)) / s, y = (r(0, 2) - r(2, 0)) / s, z = (r(1, 0) - r(0, 1)) / s;
  } else if (r(0, 0) > r(1, 1) && r(0, 0) > r(2, 2)) {
    const double s = 2 * std::sqrt(1 + r(0, 0) - r(1, 1) - r(2, 2));
    w = (r(2, 1) - r(1, 2)) / s, x = s / 4, y = (r(0, 1) + r(1, 0)) / s, z = (r(0, 2) + r(2, 0)) / s;
  } else if (r(1, 1) > r(2, 2)) {
    const double s = 2 * std::sqrt(1 + r(1, 1) - r(0, 0) - r(2, 2));
    w = (r(0, 2) - r(2, 0)) / s, x = (r(0, 1) + r(1, 0)) / s, y = s / 4, z = (r(1, 2) + r(2, 1)) / s;
  } else {
    const double s = 2 * std::sqrt(1 + r(2, 2) - r(0, 0) - r(1, 1));
    w = (r(1, 0) - r(0, 1)) / s, x = (r(0, 2) + r(2, 0)) / s, y = (r(1, 2) + r(2, 1)) / s, z = s / 4;
  }
  return {x, y, z, w};
}

json cloth_json(const Simulation& sim, ClothId id, const ClothLabel& label) {
  const ClothSpec& spec = sim.spec(id);
  const ClothHealth& health = sim.health(id);  // divergences so far (a diverged cloth is put back at once)
  json pinned = json::array();
  for (const Pin& pin : sim.pins(id)) {
    json p{{"particle", pin.particle}, {"position", vec_json(pin.position)}, {"velocity", vec_json(pin.velocity)}};
    if (pin.grabbed) p["target"] = vec_json(pin.target);
    if (pin.angular_velocity != Vec3::Zero()) {
      p["pivot"] = vec_json(pin.pivot);
      p["angular_velocity"] = vec_json(pin.angular_velocity);
    }
    pinned.push_back(std::move(p));
  }
  json edge_pins = json::array();
  for (const EdgePin& e : spec.edge_pins)
    edge_pins.push_back(
        {{"edge", lattice_edge_name(e.edge)}, {"angular_velocity", vec_json(e.angular_velocity)}, {"angle", e.angle}});
  json out{{"id", id},
           {"material", label.material},
           {"width", spec.width},
           {"height", spec.height},
           {"nx", spec.nx},
           {"ny", spec.ny},
           {"origin", vec_json(spec.origin)},
           {"u_axis", vec_json(spec.u_axis)},
           {"v_axis", vec_json(spec.v_axis)},
           {"shape", shape_json(spec.shape)},
           {"particles", sim.model(id).present_count()},
           {"particle_mass", sim.model(id).mass},
           {"gravity", vec_json(spec.forces.gravity)},
           {"damping", spec.forces.damping},
           {"wind",
            {{"model", wind_model_name(spec.forces.wind.model)},
             {"velocity", vec_json(spec.forces.wind.velocity)},
             {"coefficient", spec.forces.wind.coefficient}}},
           {"pins", pin_preset_name(spec.pins)},
           {"edge_pins", std::move(edge_pins)},
           {"pinned", std::move(pinned)},
           {"thickness", sim.model(id).thickness},
           {"self_collision", spec.self_collision},
           {"divergence_count", health.divergence_count}};
  if (!label.name.empty()) out["name"] = label.name;
  if (spec.fabric) {
    out["fabric"] = fabric_json(*spec.fabric, label.fabric);
  } else if (spec.areal_density > 0) {
    out["areal_density"] = spec.areal_density;
  }
  // Without a fabric every spring type is the material's; with one, only those that override it.
  if (!spec.fabric || spec.overrides.structural) out["structural"] = spring_json(spec.material.structural);
  if (!spec.fabric || spec.overrides.shear) out["shear"] = spring_json(spec.material.shear);
  if (!spec.fabric || spec.overrides.flex) out["flex"] = spring_json(spec.material.flex);
  out["lattice"] = lattice_json(sim.model(id));
  return out;
}

json obstacle_json(const Simulation& sim, ObstacleId id) {
  const Obstacle& o = sim.obstacle(id);
  json out{{"id", id},
           {"shape", obstacle_shape_name(o.shape)},
           {"center", vec_json(o.center)},
           {"velocity", vec_json(o.velocity)},
           {"angular_velocity", vec_json(o.angular_velocity)},
           {"static_friction", o.contact.static_friction},
           {"kinetic_friction", o.contact.kinetic_friction},
           {"restitution", o.contact.restitution},
           {"relaxation", o.contact.relaxation}};
  switch (o.shape) {
    case ObstacleShape::sphere:
      out["radius"] = o.radius;
      break;
    case ObstacleShape::box:
    case ObstacleShape::cylinder: {
      if (o.shape == ObstacleShape::box) {
        out["half_extents"] = vec_json(o.half_extents);
      } else {
        out["radius"] = o.radius;
        out["half_height"] = o.half_height;
      }
      const std::array<double, 4> q = quaternion_from_rotation(o.rotation);
      out["orientation"] = json::array({q[0], q[1], q[2], q[3]});
      break;
    }
    case ObstacleShape::plane:
      out["normal"] = vec_json(o.normal);
      break;
  }
  return out;
}

json integrator_json(const Stepping& s) {
  return {{"method", method_name(s.method)},
          {"dt", s.dt},
          {"auto_dt", s.auto_dt},
          {"substeps", s.substeps > 0 ? json(s.substeps) : json("auto")},
          {"safety", s.safety},
          {"tolerance", s.tolerance},
          {"max_substeps", s.max_substeps},
          {"newton_tolerance", s.newton_tolerance},
          {"newton_iterations", s.newton_iterations},
          {"newton_must_converge", s.newton_must_converge},
          {"linear_solver", linear_solver_name(s.linear_solver)},
          {"cg_tolerance", s.cg_tolerance}};
}

std::string topology_message(ClothId id, const ClothModel& m) {
  const int nx = m.nx, ny = m.ny;
  std::string out;
  out.reserve(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny) * 48 + 128);
  out += "{\"type\":\"topology\",\"cloth\":" + std::to_string(id) + ",\"nx\":" + std::to_string(nx) +
         ",\"ny\":" + std::to_string(ny);
  char buf[64];
  // A comma-separated list of numbers, each printed by `print` into buf.
  const auto list = [&](const char* name, std::size_t count, auto&& print) {
    out += ",\"";
    out += name;
    out += "\":[";
    for (std::size_t k = 0; k < count; ++k) {
      if (k > 0) out += ',';
      out.append(buf, static_cast<std::size_t>(print(k)));
    }
    out += ']';
  };
  if (m.cut) {
    const std::vector<int>& vertices = m.cut->vertices;
    list("vertices", vertices.size(), [&](std::size_t k) { return std::snprintf(buf, sizeof buf, "%d", vertices[k]); });
  }
  const std::vector<int> triangles = surface_triangles(m);
  list("triangles", triangles.size(),
       [&](std::size_t k) { return std::snprintf(buf, sizeof buf, "%d", triangles[k]); });
  const std::size_t sent = static_cast<std::size_t>(m.present_count());
  list("uvs", 2 * sent, [&](std::size_t k) {
    const int p = m.cut ? m.cut->vertices[k / 2] : static_cast<int>(k / 2);
    const double uv = k % 2 == 0 ? (nx > 1 ? static_cast<double>(p % nx) / (nx - 1) : 0.0)
                                 : (ny > 1 ? static_cast<double>(p / nx) / (ny - 1) : 0.0);
    return std::snprintf(buf, sizeof buf, "%.6g", uv);
  });
  out += '}';
  return out;
}

}  // namespace drape::protocol
