#include "protocol_schema.hpp"

#include "drape/core/cloth.hpp"
#include "drape/core/forces.hpp"
#include "drape/core/integrator.hpp"
#include "drape/core/material.hpp"
#include "drape/core/obstacle.hpp"

namespace drape::protocol {
namespace {

// Field builders: name, unit, doc, then the range.
Field number(std::string name, std::string unit, std::string doc, double min, double max, bool exclusive_min = false,
             std::string default_value = "") {
  Field f;
  f.name = std::move(name);
  f.kind = Kind::number;
  f.unit = std::move(unit);
  f.doc = std::move(doc);
  f.min = min;
  f.max = max;
  f.exclusive_min = exclusive_min;
  f.default_value = std::move(default_value);
  return f;
}
Field positive(std::string name, std::string unit, std::string doc, double max, std::string default_value = "") {
  return number(std::move(name), std::move(unit), std::move(doc), 0.0, max, true, std::move(default_value));
}
Field integer(std::string name, std::string doc, double min, double max, std::string default_value = "") {
  Field f = number(std::move(name), "", std::move(doc), min, max, false, std::move(default_value));
  f.kind = Kind::integer;
  return f;
}
Field vec3(std::string name, std::string unit, std::string doc, double limit, std::string default_value = "") {
  Field f = number(std::move(name), std::move(unit), std::move(doc), -limit, limit, false, std::move(default_value));
  f.kind = Kind::vec3;
  return f;
}
Field boolean(std::string name, std::string doc, std::string default_value = "") {
  Field f;
  f.name = std::move(name);
  f.kind = Kind::boolean;
  f.doc = std::move(doc);
  f.default_value = std::move(default_value);
  return f;
}
Field text(std::string name, std::string doc, double max_length) {
  Field f;
  f.name = std::move(name);
  f.kind = Kind::string;
  f.doc = std::move(doc);
  f.min = 1;
  f.max = max_length;
  return f;
}
Field choice(std::string name, std::string doc, std::vector<std::string> choices, std::string default_value = "") {
  Field f;
  f.name = std::move(name);
  f.kind = Kind::choice;
  f.doc = std::move(doc);
  f.choices = std::move(choices);
  f.default_value = std::move(default_value);
  return f;
}
Field object(std::string name, const ObjectDef& def, std::string doc, Kind kind = Kind::object) {
  Field f;
  f.name = std::move(name);
  f.kind = kind;
  f.doc = std::move(doc);
  f.object = &def;
  return f;
}
Field id_field(std::string name, std::string doc) {
  Field f = integer(std::move(name), std::move(doc), 0, 2147483647);
  return f;
}
Field required(Field f) {
  f.required = true;
  return f;
}

template <typename Enum, typename NameOf>
std::vector<std::string> names_of(std::initializer_list<Enum> values, NameOf name_of) {
  std::vector<std::string> names;
  for (Enum v : values) names.emplace_back(name_of(v));
  return names;
}
std::vector<std::string> pin_preset_names() {
  return names_of({PinPreset::none, PinPreset::top_corners, PinPreset::top_edge, PinPreset::nail}, pin_preset_name);
}
std::vector<std::string> edge_names() {
  return names_of({LatticeEdge::left, LatticeEdge::right, LatticeEdge::bottom, LatticeEdge::top}, lattice_edge_name);
}
std::vector<std::string> wind_model_names() {
  return names_of({WindModel::none, WindModel::viscous, WindModel::aerodynamic}, wind_model_name);
}
std::vector<std::string> shape_names() {
  return names_of({ObstacleShape::sphere, ObstacleShape::box, ObstacleShape::plane, ObstacleShape::cylinder},
                  obstacle_shape_name);
}
// The protocol's cloth shapes: the whole lattice, or one of the core's outlines.
std::vector<std::string> cloth_shape_names() {
  std::vector<std::string> names{"rectangle"};
  for (ShapeKind k : {ShapeKind::disc, ShapeKind::ellipse, ShapeKind::polygon}) names.emplace_back(shape_kind_name(k));
  return names;
}
std::vector<std::string> method_names() {
  std::vector<std::string> names;
  for (Method m : all_methods()) names.emplace_back(method_name(m));
  return names;
}
std::vector<std::string> linear_solver_names() {
  std::vector<std::string> names;
  for (LinearSolver s : all_linear_solvers()) names.emplace_back(linear_solver_name(s));
  return names;
}

// --- inner objects ---

const ObjectDef& spring_def() {
  static const ObjectDef def{"spring",
                             "Hooke's law with damping along one spring type: f = (k (L - L0) + c (dv . n)) n.",
                             {positive("stiffness", "N/m", "spring constant k", 1e7),
                              number("damping", "N*s/m", "damping coefficient c along the spring", 0, 1e3)}};
  return def;
}

const ObjectDef& wind_def() {
  static const ObjectDef def{
      "wind",
      "Air moving at a uniform velocity. viscous: F = c (u - v) per particle (of a fabric: per inner "
      "particle, and in proportion to mass on the others); aerodynamic: "
      "F = c A ((u - v) . n) n per triangle, shared by its three particles.",
      {choice("model", "wind force model", wind_model_names(), "none"),
       vec3("velocity", "m/s", "air velocity u", 1e3, "[0, 0, 0]"),
       number("coefficient", "N*s/m or N*s/m^3", "c: per particle (viscous) or per unit area (aerodynamic)", 0, 1e6,
              false, "0")}};
  return def;
}

const ObjectDef& fabric_def() {
  static const ObjectDef def{
      "fabric",
      "A fabric in physical units, mapped onto the lattice so that the cloth behaves alike at every resolution "
      "(README, \"Fabric in physical units\"); omitted fields keep the preset's values if one is named, else the "
      "cloth's current fabric's, or the defaults. It sets the particle mass and replaces the structural, shear and flex springs, except those given "
      "explicitly after it.",
      {choice("preset", "a named fabric to start from (README, \"Fabric presets\"); the members given with it change it",
              fabric_preset_names()),
       positive("density", "kg/m^2", "areal density rho", 1e3, "0.2"),
       positive("stretch_u", "N/m", "membrane stiffness along u (warp), above the shear's share", 1e9, "1000"),
       positive("stretch_v", "N/m", "membrane stiffness along v (weft), above the shear's share", 1e9, "1000"),
       positive("shear", "N/m", "in-plane shear stiffness G", 1e9, "10"),
       positive("bending_u", "N*m", "bending rigidity of the u lines (the strip along u)", 1e3, "1e-05"),
       positive("bending_v", "N*m", "bending rigidity of the v lines", 1e3, "1e-05"),
       number("stretch_damping", "N*s/m", "viscous membrane damping, at least the shear damping's share", 0, 1e6,
              false, "0.01"),
       number("shear_damping", "N*s/m", "viscous shear damping", 0, 1e6, false, "0"),
       number("bending_damping", "N*m*s", "viscous bending damping", 0, 1e3, false, "0"),
       number("relaxation_time", "s",
              "damping as a relaxation time tau instead of values: stretch_damping = tau min(stretch_u, stretch_v), "
              "shear_damping = tau shear, bending_damping = tau min(bending_u, bending_v), from this command's "
              "stiffnesses; a damping given in the same command wins (not kept: the state reports the values)",
              0, 1.0),
       boolean("buckling",
               "compressed structural springs buckle: past a cell's buckling load they give way along the "
               "circular-arc curve (README, \"Buckling\") instead of resisting as in tension",
               "true")}};
  return def;
}

// The parameters a running cloth can change without being rebuilt (set_params).
std::vector<Field> parameter_fields() {
  return {object("fabric", fabric_def(), "the cloth as a fabric in physical units (replaces the springs below)"),
          object("structural", spring_def(), "springs (i,j)-(i+1,j) and (i,j)-(i,j+1)"),
          object("shear", spring_def(), "springs (i,j)-(i+1,j+1) and (i+1,j)-(i,j+1)"),
          object("flex", spring_def(), "springs (i,j)-(i+2,j) and (i,j)-(i,j+2)"),
          positive("particle_mass", "kg", "mass of every particle (of a fabric: of an inner one)", 1e2, "0.001"),
          vec3("gravity", "m/s^2", "gravitational acceleration g", 1e3, "[0, -9.8, 0]"),
          number("damping", "N*s/m",
                 "global damping: F = -c v on every particle (of a fabric: on an inner one, and in proportion to "
                 "mass on the others)",
                 0, 1e3, false, "0"),
          object("wind", wind_def(), "wind acting on this cloth"),
          positive("thickness", "m",
                   "contact keeps the cloth's surface this far from itself and other cloths (at most half the "
                   "smaller lattice spacing; default a quarter of it)",
                   1),
          boolean("self_collision", "contact of the cloth with itself", "true")};
}

const ObjectDef& edge_pin_def() {
  static const ObjectDef def{
      "edge_pin",
      "An edge of the lattice held by pins that turn together about the axis along angular_velocity through the "
      "edge's midpoint (where the cloth is built); a zero angular_velocity holds it still.",
      {required(choice("edge",
                       "left: column i = 0, right: i = nx - 1, bottom: row j = 0, top: j = ny - 1 (of a cut cloth: "
                       "the outline's side, the first or last particle of each row or column)",
                       edge_names())),
       vec3("angular_velocity", "rad/s", "the edge's spin omega: it turns by |omega| t about omega", 1e3, "[0, 0, 0]"),
       number("angle", "rad", "the whole turn, after which the edge holds still (0: it turns on)", 0.0, 1e6, false,
              "0")}};
  return def;
}

const ObjectDef& cloth_shape_def() {
  static const ObjectDef def = [] {
    Field radii = number("radii", "m", "an ellipse's semi-axes along u_axis and v_axis", 0.0, 1e4, true);
    radii.kind = Kind::vec2;
    Field center = number("center", "m", "a disc's or an ellipse's centre (default: the lattice's middle)", -1e4, 1e4);
    center.kind = Kind::vec2;
    Field points = number(
        "points", "m", "a polygon's corners in order (the last joins the first); it must not cross itself", -1e4, 1e4);
    points.kind = Kind::vec2_array;
    points.min_items = 3;
    points.max_items = 1000;
    return ObjectDef{
        "cloth_shape",
        "The outline the cloth is cut to, in its lattice's plane: [s, t] lies s m along u_axis and t m along v_axis "
        "from particle (0, 0), so the lattice spans [0, width] x [0, height]. The cells whose four corners lie inside "
        "(or on) the outline are kept; particles of no kept cell are absent: never moved, contacted, pinned or sent "
        "(section 4.3). The outline must lie within the lattice and keep one piece of cells joined along their "
        "edges; members of another type are refused.",
        {required(choice("type", "rectangle: the whole lattice; disc, ellipse or polygon: cut to that outline",
                         cloth_shape_names())),
         center, positive("radius", "m", "a disc's radius", 1e4), radii, points}};
  }();
  return def;
}

// Shape, resolution, placement and pins: changing these rebuilds the cloth.
std::vector<Field> geometry_fields() {
  return {
      positive("width", "m", "size along u_axis", 100, "1"),
      positive("height", "m", "size along v_axis", 100, "1"),
      integer("nx", "particles along u_axis (nx * ny >= 2)", 1, 4096, "32"),
      integer("ny", "particles along v_axis", 1, 4096, "32"),
      positive("particles_per_metre", "1/m", "if given, sets nx = round(width * ppm) + 1 and ny likewise", 1e3),
      vec3("origin", "m", "position of particle (0, 0)", 1e4, "[-0.5, 0, 0]"),
      vec3("u_axis", "", "direction of the lattice's i axis (normalised)", 1e3, "[1, 0, 0]"),
      vec3("v_axis", "", "direction of the lattice's j axis, not parallel to u_axis", 1e3, "[0, 1, 0]"),
      positive("areal_density", "kg/m^2", "if given, particle mass = density * width * height / (nx * ny)", 1e3),
      choice("material",
             "the seed's per-spring material preset (clears a fabric); explicit structural/shear/flex values "
             "override it. A new cloth with neither a material nor a fabric is the canvas fabric",
             material_preset_names()),
      object("shape", cloth_shape_def(), "the outline the cloth is cut to (default: the whole rectangular lattice)"),
      choice("pins", "pin layout: the top edge is row j = ny - 1 (of a cut cloth: its highest row with particles)",
             pin_preset_names(), "none"),
      object("edge_pins", edge_pin_def(), "edges held, still or turning, after the pins' layout", Kind::object_array)};
}

const ObjectDef& cloth_fields_def() {
  static const ObjectDef def = [] {
    ObjectDef d{"cloth", "A cloth: geometry, material, forces and pins. Omitted fields keep their defaults.", {}};
    d.fields.push_back(text("name", "label shown by viewers", 64));
    for (Field& f : geometry_fields()) d.fields.push_back(std::move(f));
    for (Field& f : parameter_fields()) d.fields.push_back(std::move(f));
    return d;
  }();
  return def;
}

std::vector<Field> obstacle_fields(bool shape_required) {
  Field shape = choice("shape", "obstacle shape", shape_names());
  shape.required = shape_required;
  return {shape,
          vec3("center", "m", "sphere, box or cylinder centre; for a plane, a point on it", 1e4, "[0, 0, 0]"),
          vec3("velocity", "m/s", "constant velocity: the obstacle moves as center + velocity * t", 1e3, "[0, 0, 0]"),
          vec3("angular_velocity", "rad/s",
               "constant spin omega about the centre: the surface at p moves at velocity + omega x (p - center), "
               "which friction passes on to the cloth",
               1e3, "[0, 0, 0]"),
          positive("radius", "m", "sphere or cylinder radius", 1e3, "0.25"),
          vec3("half_extents", "m", "box half sizes along its local axes, each > 0", 1e3, "[0.25, 0.25, 0.25]"),
          positive("half_height", "m", "cylinder: half its length along its axis, the local y axis (capped ends)", 1e3,
                   "0.25"),
          [] {
            Field q;
            q.name = "orientation";
            q.kind = Kind::quaternion;
            q.doc =
                "box or cylinder rotation as a quaternion [x, y, z, w] (normalised); a cylinder's axis is its "
                "local y axis, upright by default";
            q.min = -1e3;
            q.max = 1e3;
            q.default_value = "[0, 0, 0, 1]";
            return q;
          }(),
          vec3("normal", "", "plane: outward normal of the free side (normalised)", 1e3, "[0, 1, 0]"),
          number("static_friction", "", "mu_s: a particle sticks while |v_t| <= mu_s |dv_n|", 0, 10, false, "0.5"),
          number("kinetic_friction", "", "mu_k <= mu_s: sliding friction", 0, 10, false, "0.4"),
          number("restitution", "", "e: inward normal velocity becomes -e v_n", 0, 1, false, "0"),
          number("relaxation", "",
                 "c: extra outward velocity c min(d / dt, |u| + 1 m/s) for depth d, u the obstacle velocity", 0, 1,
                 false, "0")};
}

const ObjectDef& obstacle_fields_def() {
  static const ObjectDef def{"obstacle", "A rigid sphere, oriented box, oriented capped cylinder or infinite plane.",
                             obstacle_fields(true)};
  return def;
}

std::vector<Field> integrator_fields() {
  Field substeps;
  substeps.name = "substeps";
  substeps.kind = Kind::steps_or_auto;
  substeps.doc =
      "steps per frame, or \"auto\": as many as dt and the stable-step estimate (implicit methods: the error "
      "control) need";
  substeps.min = 1;
  substeps.max = 100000;
  substeps.default_value = "\"auto\"";
  return {choice("method", "integrator", method_names(), "rk4"),
          number("dt", "s", "largest step", 1e-9, 1, false, "1/600"),
          boolean("auto_dt",
                  "keep every step under safety * stable_dt; implicit methods: choose it by an error control against "
                  "tolerance",
                  "true"),
          substeps,
          number("safety", "", "fraction of the stable-step estimate used with auto_dt", 0, 1, true, "0.8"),
          number("tolerance", "m",
                 "dopri5, and the implicit methods with auto_dt: error allowed per step (relative above 1 m)", 1e-12,
                 1e-1, false, "1e-6"),
          integer("max_substeps", "cap on steps per frame", 1, 1e6, "100000"),
          number("newton_tolerance", "m",
                 "implicit methods: Newton's iteration stops when no particle's position defect, or update, is larger",
                 1e-12, 1e-1, false, "1e-6"),
          integer("newton_iterations", "implicit methods: Newton iterations before a step is retried in halves", 1,
                  1000, "20"),
          boolean("newton_must_converge",
                  "implicit methods: false takes the iterate after newton_iterations whatever its defect, never "
                  "retrying (1 iteration: the linearised step of production solvers)",
                  "true"),
          choice("linear_solver",
                 "implicit methods: Newton's linear solves by sparse Cholesky (exact) or by Jacobi-preconditioned "
                 "conjugate gradients stopped at cg_tolerance",
                 linear_solver_names(), "cholesky"),
          number("cg_tolerance", "", "linear_solver cg: the relative residual its solves stop at", 1e-12, 0.5, false,
                 "1e-3")};
}

const ObjectDef& integrator_fields_def() {
  static const ObjectDef def{"integrator", "Time stepping of every cloth.", integrator_fields()};
  return def;
}

std::vector<Field> cloth_contact_fields() {
  return {boolean("enabled", "contact between different cloths", "true"),
          number("static_friction", "",
                 "mu_s between cloth layers: they stick while the slip is within mu_s times the push", 0, 100, false,
                 "0.3"),
          number("kinetic_friction", "", "mu_k <= mu_s between sliding layers", 0, 100, false, "0.25")};
}

const ObjectDef& cloth_contact_fields_def() {
  static const ObjectDef def{"cloth_contact", "Contact between cloth surfaces, world-wide.", cloth_contact_fields()};
  return def;
}

const ObjectDef& scene_fields_def() {
  static const ObjectDef def{
      "scene",
      "A whole world: cloths, obstacles and integrator. Scene files under protocol/scenes/ use this format.",
      {text("name", "scene name", 64), text("description", "one line for the scene picker", 500),
       integer("version", "scene format version", 1, 1, "1"), boolean("paused", "start paused", "false"),
       boolean("sleep", "let cloths at rest sleep (skip their steps until something changes)", "true"),
       object("integrator", integrator_fields_def(), "time stepping"),
       object("cloth_contact", cloth_contact_fields_def(), "contact between cloths and friction between layers"),
       object("cloths", cloth_fields_def(), "the cloths, given ids 0, 1, ... in order", Kind::object_array),
       object("obstacles", obstacle_fields_def(), "the obstacles, given ids 0, 1, ... in order", Kind::object_array)}};
  return def;
}

// --- messages ---

ObjectDef message(std::string type, std::string doc, std::vector<Field> fields) {
  ObjectDef d{std::move(type), std::move(doc), std::move(fields)};
  d.is_message = true;
  return d;
}

Field cloth_selector() { return id_field("cloth", "cloth id; omitted: every cloth"); }
Field cloth_target() { return required(id_field("cloth", "cloth id")); }
Field obstacle_target() { return required(id_field("obstacle", "obstacle id")); }
std::vector<Field> particle_selector() {
  return {integer("particle", "particle index j * nx + i", 0, 2147483647),
          integer("i", "lattice column, with j", 0, 4095), integer("j", "lattice row, with i", 0, 4095)};
}
template <typename... Parts>
std::vector<Field> concat(Parts... parts) {
  std::vector<Field> all;
  (all.insert(all.end(), parts.begin(), parts.end()), ...);
  return all;
}

std::vector<ObjectDef> build_messages() {
  std::vector<ObjectDef> m;
  m.push_back(message("get_state", "Replies with the whole state (as in the state message).", {}));
  m.push_back(message("set_params", "Changes forces and spring coefficients of one cloth or all, keeping its motion.",
                      concat(std::vector<Field>{cloth_selector()}, parameter_fields())));
  m.push_back(message("set_material", "Applies a material preset's spring coefficients to one cloth or all.",
                      {cloth_selector(), required(choice("preset", "material preset", material_preset_names()))}));
  {
    std::vector<Field> fields = cloth_fields_def().fields;
    m.push_back(
        message("add_cloth", "Adds a cloth at rest in its flat initial shape. The reply carries its id.", fields));
    fields.insert(fields.begin(), cloth_selector());
    m.push_back(message("reset",
                        "Rebuilds one cloth or all at rest in the flat initial shape. Given fields change the "
                        "cloth's description first; omitted ones keep their current values.",
                        fields));
  }
  m.push_back(message("remove_cloth", "Removes a cloth.", {cloth_target()}));
  m.push_back(message("pause", "Stops the simulation clock; frames stop until something changes.", {}));
  m.push_back(message("resume", "Restarts the simulation clock.", {}));
  m.push_back(message("step", "Advances the given number of frames at the frame rate, then pauses.",
                      {integer("frames", "frames to advance", 1, 100000, "1")}));
  m.push_back(
      message("set_integrator", "Changes the time stepping; omitted fields keep their values.", integrator_fields()));
  m.push_back(message("set_cloth_contact",
                      "Changes contact between cloths and the friction between layers; omitted fields keep their "
                      "values.",
                      cloth_contact_fields()));
  m.push_back(message("add_obstacle", "Adds an obstacle. The reply carries its id.", obstacle_fields(true)));
  m.push_back(message("update_obstacle", "Changes an obstacle; omitted fields keep their values.",
                      concat(std::vector<Field>{obstacle_target()}, obstacle_fields(false))));
  m.push_back(message("remove_obstacle", "Removes an obstacle.", {obstacle_target()}));
  m.push_back(
      message("pin",
              "Pins one particle (by particle, or by i and j) at position (default: where it is) moving "
              "with velocity, or replaces all pins with a preset.",
              concat(std::vector<Field>{cloth_target()}, particle_selector(),
                     std::vector<Field>{vec3("position", "m", "where the pin holds the particle", 1e4),
                                        vec3("velocity", "m/s", "pin velocity", 1e3, "[0, 0, 0]"),
                                        choice("preset", "replace all pins with this layout", pin_preset_names())})));
  m.push_back(message("unpin", "Frees one particle, or every particle with all: true.",
                      concat(std::vector<Field>{cloth_target()}, particle_selector(),
                             std::vector<Field>{boolean("all", "free every particle of the cloth")})));
  m.push_back(message("grab",
                      "Drags a particle towards target, as a mouse drag does; send it again to move the target.",
                      concat(std::vector<Field>{cloth_target()}, particle_selector(),
                             std::vector<Field>{required(vec3("target", "m", "where to drag the particle", 1e4))})));
  m.push_back(message("release", "Lets go of a grabbed particle.",
                      concat(std::vector<Field>{cloth_target()}, particle_selector())));
  m.push_back(message("subscribe",
                      "Chooses this connection's frame stream. Omitted fields keep their values; a connection "
                      "starts at the server's rate, f32, with frames.",
                      {positive("rate", "1/s", "frames per second at most (capped at the server's rate)", 1e3),
                       choice("encoding", "position encoding of binary frames", encoding_names(), "f32"),
                       boolean("frames", "false: no binary frames, only JSON messages", "true")}));
  m.push_back(message("load_scene", "Replaces the whole world with a scene, given inline or by name.",
                      {object("scene", scene_fields_def(), "the scene itself"),
                       text("name", "a scene of the server's scene directory, without .json", 64)}));
  m.push_back(message("snapshot", "Saves the whole world under a name (at most 16 are kept).",
                      {text("name", "snapshot name", 64)}));
  m.push_back(message("restore", "Puts the world back to a saved snapshot; the run continues bit for bit.",
                      {text("name", "snapshot name", 64)}));
  return m;
}

}  // namespace

const std::string& subprotocol() {
  static const std::string name = "drape." + std::to_string(kVersion);
  return name;
}

const std::vector<std::string>& encoding_names() {
  static const std::vector<std::string> names{"f32", "q16"};
  return names;
}

const std::vector<const ObjectDef*>& client_messages() {
  static const std::vector<ObjectDef> messages = build_messages();
  static const std::vector<const ObjectDef*> pointers = [] {
    std::vector<const ObjectDef*> p;
    for (const ObjectDef& m : messages) p.push_back(&m);
    return p;
  }();
  return pointers;
}

const ObjectDef* find_message(const std::string& type) {
  for (const ObjectDef* m : client_messages())
    if (m->name == type) return m;
  return nullptr;
}

const ObjectDef& scene_def() { return scene_fields_def(); }
const ObjectDef& cloth_def() { return cloth_fields_def(); }
const ObjectDef& obstacle_def() { return obstacle_fields_def(); }
const ObjectDef& integrator_def() { return integrator_fields_def(); }

}  // namespace drape::protocol
