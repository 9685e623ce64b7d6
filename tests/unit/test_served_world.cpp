// Commands applied to the served world: their effects on the simulation, and every refusal
// leaving the world unchanged.

#include <gtest/gtest.h>

#include <cmath>

#include "frame_codec.hpp"
#include "protocol_test_support.hpp"
#include "served_world.hpp"
#include "test_support.hpp"

namespace drape {
namespace {

using nlohmann::json;
using test::command;
namespace code = protocol::code;

constexpr double kFrame = 1.0 / 60.0;

// A world loaded from a scene that must be valid.
std::unique_ptr<ServedWorld> world_with(const json& scene, long max_particles = 1L << 20) {
  auto world = std::make_unique<ServedWorld>(WorldLimits{max_particles, test::protocol_path("scenes")});
  const auto error = protocol::check_object(scene, protocol::scene_def());
  if (error) throw std::runtime_error(error->message);
  if (auto e = world->load_scene(scene)) throw std::runtime_error(e->message);
  return world;
}

// One 16 x 16 cloth, 1 m square, vertical in the x-y plane, hanging from its top edge.
json hanging_scene(const std::string& pins = "top_edge") {
  return {{"name", "test"}, {"cloths", json::array({{{"nx", 16}, {"ny", 16}, {"pins", pins}}})}};
}

void advance(ServedWorld& world, int frames) {
  for (int f = 0; f < frames; ++f) world.advance(kFrame);
}

double mean(const Field3& x, int axis) { return x.col(axis).mean(); }

void expect_error(const Applied& a, const char* error_code) {
  ASSERT_TRUE(a.error.has_value()) << "expected " << error_code;
  EXPECT_EQ(a.error->code, error_code) << a.error->message;
  EXPECT_FALSE(a.changed);
}

TEST(ServedWorld, WindPushesTheClothDownwind) {
  auto world = world_with(hanging_scene());
  const Applied a = world->apply(command(
      {{"type", "set_params"}, {"wind", {{"model", "viscous"}, {"velocity", {0, 0, 4}}, {"coefficient", 0.002}}}}));
  ASSERT_FALSE(a.error) << a.error->message;
  EXPECT_TRUE(a.changed);
  advance(*world, 60);
  const double z = mean(world->simulation().positions(0), 2);
  EXPECT_GT(z, 0.05) << "the cloth should billow towards +z";
  // And the same wind the other way pushes it back past the middle.
  world->apply(command({{"type", "set_params"}, {"cloth", 0}, {"wind", {{"velocity", {0, 0, -4}}}}}));
  advance(*world, 120);
  EXPECT_LT(mean(world->simulation().positions(0), 2), -0.05);
  EXPECT_EQ(world->simulation().spec(0).forces.wind.coefficient, 0.002);  // kept from the first command
}

TEST(ServedWorld, MaterialAndParametersReachTheCore) {
  auto world = world_with(hanging_scene());
  world->apply(command({{"type", "set_material"}, {"preset", "rubber"}}));
  EXPECT_EQ(world->simulation().spec(0).material.structural.stiffness, material_preset("rubber")->structural.stiffness);
  EXPECT_EQ(world->state_json(world->frame())["cloths"][0]["material"], "rubber");
  world->apply(command({{"type", "set_params"}, {"shear", {{"stiffness", 123}}}, {"particle_mass", 0.004}}));
  EXPECT_EQ(world->simulation().spec(0).material.shear.stiffness, 123);
  EXPECT_EQ(world->simulation().model(0).mass, 0.004);
  EXPECT_EQ(world->state_json(world->frame())["cloths"][0]["material"], "custom");
}

// A fabric through the protocol: it sets the mass and the lattice's springs (reported), a
// partial fabric keeps the other values, an explicit spring type overrides its springs, a bad
// fabric is refused by field with the world unchanged, and a material preset clears it.
TEST(ServedWorld, FabricsMapOntoTheLatticeAndBadOnesChangeNothing) {
  auto world = world_with(hanging_scene());
  const json fabric = {{"density", 0.25}, {"stretch_u", 900.0}, {"stretch_v", 600.0}, {"shear", 15.0},
                       {"bending_u", 4e-5}, {"bending_v", 2e-5}};
  ASSERT_FALSE(world->apply(command({{"type", "set_params"}, {"fabric", fabric}})).error);
  const Simulation& sim = world->simulation();
  EXPECT_DOUBLE_EQ(sim.model(0).mass, 0.25 / (15.0 * 15.0));  // an inner particle's: a cell of the 1 m square's 15 x 15
  json cloth = world->state_json(world->frame())["cloths"][0];
  EXPECT_EQ(cloth["fabric"]["stretch_v"], 600.0);
  // Buckling, on by default, reports each structural family's buckling load b = B w / L0^2 and onset.
  EXPECT_EQ(cloth["fabric"]["buckling"], true);
  EXPECT_DOUBLE_EQ(cloth["lattice"]["structural_u"]["buckling_load"].get<double>(), 4e-5 * (1.0 / 15.0) / std::pow(1.0 / 15.0, 2));
  EXPECT_DOUBLE_EQ(cloth["lattice"]["structural_v"]["buckling_onset"].get<double>(), sim.model(0).springs[1].buckling_onset);
  EXPECT_FALSE(cloth["lattice"]["shear_uv"].contains("buckling_load"));
  // Omitted: kept from the cloth's fabric, the canvas preset of a cloth that named none.
  EXPECT_EQ(cloth["fabric"]["stretch_damping"], fabric_preset("canvas")->stretch_damping);
  EXPECT_FALSE(cloth["fabric"].contains("preset"));  // its members differ from the preset's now
  EXPECT_FALSE(cloth.contains("structural") || cloth.contains("shear") || cloth.contains("flex"));
  EXPECT_EQ(cloth["lattice"]["flex_u"]["stiffness"], 0.0);
  EXPECT_DOUBLE_EQ(cloth["lattice"]["bending_u"]["stiffness"].get<double>(), sim.model(0).bending[0].stiffness);
  EXPECT_EQ(cloth["material"], "custom");
  // Partial: only the bending changes; explicit flex springs act beside the bending.
  ASSERT_FALSE(world
                   ->apply(command({{"type", "set_params"},
                                    {"fabric", {{"bending_u", 8e-5}}},
                                    {"flex", {{"stiffness", 5.0}, {"damping", 0.0}}}}))
                   .error);
  EXPECT_EQ(sim.spec(0).fabric->stretch_u, 900.0);
  EXPECT_EQ(sim.spec(0).fabric->bending_u, 8e-5);
  EXPECT_EQ(sim.model(0).springs[4].stiffness, 5.0);
  cloth = world->state_json(world->frame())["cloths"][0];
  EXPECT_EQ(cloth["flex"]["stiffness"], 5.0);
  // Damping as a relaxation time: each damping is tau times its stiffness, but for one given.
  ASSERT_FALSE(world
                   ->apply(command({{"type", "set_params"},
                                    {"fabric", {{"relaxation_time", 1e-3}, {"stretch_u", 700.0}, {"shear_damping", 0.5}}}}))
                   .error);
  EXPECT_DOUBLE_EQ(sim.spec(0).fabric->stretch_damping, 1e-3 * 600.0);  // the smaller stretch, v's
  EXPECT_EQ(sim.spec(0).fabric->shear_damping, 0.5);
  EXPECT_DOUBLE_EQ(sim.spec(0).fabric->bending_damping, 1e-3 * 2e-5);
  // Refused, by field, and nothing changes.
  const ClothModel before = sim.model(0);
  for (const auto& [bad, field] : {std::pair{json{{"density", -1.0}}, "density"}, std::pair{json{{"shear", 0.0}}, "shear"},
                                   std::pair{json{{"bending_v", 0.0}}, "bending_v"}}) {
    const protocol::CheckResult checked =
        protocol::check_message(json{{"type", "set_params"}, {"fabric", bad}}.dump());
    ASSERT_FALSE(checked.command) << bad.dump();
    EXPECT_NE(checked.error.field.find(field), std::string::npos) << checked.error.field;
  }
  // Valid alone but not together: shear above the stretch leaves the structural springs nothing.
  const Applied refused = world->apply(command({{"type", "set_params"}, {"fabric", {{"shear", 2000.0}}}}));
  expect_error(refused, code::out_of_range);
  EXPECT_NE(refused.error->message.find("fabric.stretch_u"), std::string::npos) << refused.error->message;
  EXPECT_EQ(sim.model(0).springs[0].stiffness, before.springs[0].stiffness);
  EXPECT_EQ(sim.model(0).mass, before.mass);
  EXPECT_EQ(sim.spec(0).fabric->shear, 15.0);
  // A preset keeps its name while buckling is set to what it has (on), and loses it when turned off.
  ASSERT_FALSE(world->apply(command({{"type", "set_params"}, {"fabric", {{"preset", "knit"}, {"buckling", true}}}})).error);
  EXPECT_EQ(world->state_json(world->frame())["cloths"][0]["fabric"]["preset"], "knit");
  // Buckling off: the structural springs are linear in compression, and the lattice says so.
  ASSERT_FALSE(world->apply(command({{"type", "set_params"}, {"fabric", {{"buckling", false}}}})).error);
  EXPECT_EQ(sim.model(0).springs[0].buckling_load, 0.0);
  EXPECT_EQ(sim.spec(0).fabric->bending_u, fabric_preset("knit")->bending_u);
  cloth = world->state_json(world->frame())["cloths"][0];
  EXPECT_EQ(cloth["fabric"]["buckling"], false);
  EXPECT_FALSE(cloth["fabric"].contains("preset"));
  EXPECT_FALSE(cloth["lattice"]["structural_u"].contains("buckling_load"));
  // A preset is the seed's per-spring model again, with the particle mass of the description.
  ASSERT_FALSE(world->apply(command({{"type", "set_material"}, {"preset", "silk"}})).error);
  EXPECT_FALSE(sim.spec(0).fabric.has_value());
  EXPECT_EQ(sim.model(0).springs[4].stiffness, material_preset("silk")->flex.stiffness);
  EXPECT_EQ(sim.model(0).bending[0].stiffness, 0.0);
  EXPECT_EQ(sim.model(0).mass, sim.spec(0).particle_mass);
  cloth = world->state_json(world->frame())["cloths"][0];
  EXPECT_FALSE(cloth.contains("fabric"));
}

TEST(ServedWorld, ResetRebuildsWithNewResolutionAndReportsTheTopology) {
  auto world = world_with(hanging_scene());
  EXPECT_EQ(world->take_topology_changes().changed.size(), 1u);
  advance(*world, 30);
  const Applied a = world->apply(command({{"type", "reset"}, {"cloth", 0}, {"nx", 8}, {"ny", 4}, {"pins", "nail"}}));
  ASSERT_FALSE(a.error);
  EXPECT_EQ(world->simulation().model(0).particle_count(), 32);
  EXPECT_EQ(world->simulation().pins(0).size(), 1u);
  const ServedWorld::TopologyChanges changes = world->take_topology_changes();
  ASSERT_EQ(changes.changed.size(), 1u);
  const json topology = json::parse(changes.changed[0].second);
  EXPECT_EQ(topology["nx"], 8);
  EXPECT_EQ(topology["triangles"].size(), 7u * 3u * 6u);
  EXPECT_EQ(topology["uvs"].size(), 64u);
  // The flat initial shape again: every particle at rest.
  EXPECT_EQ(world->simulation().velocities(0).abs().maxCoeff(), 0.0);
  // A reset without fields restarts the same cloth, and sends no new topology.
  world->apply(command({{"type", "reset"}}));
  EXPECT_TRUE(world->take_topology_changes().changed.empty());
}

TEST(ServedWorld, TopologyTrianglesAreCounterClockwiseAboutTheClothNormal) {
  ClothSpec grid;
  grid.nx = 3;
  grid.ny = 2;
  const json t = json::parse(protocol::topology_message(0, make_cloth_model(grid)));
  EXPECT_FALSE(t.contains("vertices"));  // a whole lattice sends every particle
  EXPECT_EQ(t["triangles"], json({0, 1, 4, 0, 4, 3, 1, 2, 5, 1, 5, 4}));
  EXPECT_EQ(t["uvs"], json({0, 0, 0.5, 0, 1, 0, 0, 1, 0.5, 1, 1, 1}));
  // Particle (i, j) sits at i along u, j along v: (b - a) x (d - a) points along u x v.
  Simulation sim;
  const ClothId id = sim.add_cloth(ClothSpec{});
  const Field3& x = sim.positions(id);
  const int nx = sim.model(id).nx;
  const Vec3 a = x.row(0).transpose(), b = x.row(1).transpose(), d = x.row(nx + 1).transpose();
  EXPECT_GT((b - a).cross(d - a).dot(ClothSpec{}.u_axis.cross(ClothSpec{}.v_axis)), 0.0);
}

// Edges that turn and obstacles that spin: set, echoed by the state, and bad values refused by
// name with the world unchanged.
// A cut cloth: its topology lists the vertices its frames carry, its frames carry only those,
// its absent particles cannot be pinned, and bad outlines are refused by field with the world
// unchanged.
TEST(ServedWorld, CutClothsSendOnlyTheirParticlesAndBadShapesChangeNothing) {
  // The 3 x 3 example of PROTOCOL.md 4.3: a polygon around the two left cells.
  auto small = world_with(
      {{"name", "cut"},
       {"cloths",
        json::array({{{"nx", 3},
                      {"ny", 3},
                      {"shape", {{"type", "polygon"}, {"points", {{0, 0}, {0.5, 0}, {0.5, 1}, {0, 1}}}}}}})}});
  const auto example = small->take_topology_changes().changed;
  ASSERT_EQ(example.size(), 1u);
  EXPECT_EQ(json::parse(example[0].second),
            json::parse(R"({"type":"topology","cloth":0,"nx":3,"ny":3,"vertices":[0,1,3,4,6,7],)"
                        R"("triangles":[0,1,3,0,3,2,2,3,5,2,5,4],"uvs":[0,0,0.5,0,0,0.5,0.5,0.5,0,1,0.5,1]})"));

  auto world = world_with(
      {{"name", "round"},
       {"cloths",
        json::array(
            {{{"nx", 21}, {"ny", 21}, {"pins", "top_corners"}, {"shape", {{"type", "disc"}, {"radius", 0.45}}}}})}});
  const Simulation& sim = world->simulation();
  const ClothModel& m = sim.model(0);
  const auto changes = world->take_topology_changes().changed;
  ASSERT_EQ(changes.size(), 1u);
  const json topology = json::parse(changes[0].second);
  const std::vector<int> vertices = topology["vertices"].get<std::vector<int>>();
  EXPECT_EQ(vertices, m.cut->vertices);
  EXPECT_EQ(topology["uvs"].size(), 2 * vertices.size());
  for (int k : topology["triangles"].get<std::vector<int>>()) {
    ASSERT_GE(k, 0);
    ASSERT_LT(k, static_cast<int>(vertices.size()));
  }
  json cloth = world->state_json(world->frame())["cloths"][0];
  EXPECT_EQ(cloth["shape"], json({{"type", "disc"}, {"radius", 0.45}}));
  EXPECT_EQ(cloth["particles"], static_cast<int>(vertices.size()));
  // A frame carries the present particles, in the topology's order.
  advance(*world, 20);
  world->mark_all_moved();
  ASSERT_EQ(world->frame_cloths().size(), 1u);
  const Field3& sent = *world->frame_cloths()[0].positions;
  ASSERT_EQ(sent.rows(), static_cast<Eigen::Index>(vertices.size()));
  for (std::size_t k = 0; k < vertices.size(); ++k) {
    ASSERT_TRUE((sent.row(static_cast<Eigen::Index>(k)) == sim.positions(0).row(vertices[k])).all());
  }
  // Particle 0, a corner of the lattice, is outside the disc.
  for (const json& pin : {json{{"type", "pin"}, {"cloth", 0}, {"particle", 0}},
                          json{{"type", "grab"}, {"cloth", 0}, {"i", 0}, {"j", 0}, {"target", {0, 0, 0}}}}) {
    const Applied a = world->apply(command(pin));
    expect_error(a, code::out_of_range);
    EXPECT_NE(a.error->message.find("outside the cloth's shape"), std::string::npos) << a.error->message;
  }
  ASSERT_FALSE(
      world
          ->apply(command(
              {{"type", "grab"}, {"cloth", 0}, {"particle", vertices[vertices.size() / 2]}, {"target", {0, 0.5, 0.3}}}))
          .error);
  // Bad outlines: refused, naming the field, and nothing changes.
  const auto refused = [&](const json& shape, const std::string& expected) {
    const auto hash = test::state_hash(sim);
    const Applied a = world->apply(command({{"type", "reset"}, {"cloth", 0}, {"shape", shape}}));
    expect_error(a, code::out_of_range);
    if (a.error) {
      EXPECT_NE(a.error->message.find(expected), std::string::npos) << a.error->message;
    }
    EXPECT_EQ(test::state_hash(sim), hash);
    EXPECT_EQ(world->state_json(world->frame())["cloths"][0]["shape"], cloth["shape"]);
  };
  refused({{"type", "disc"}, {"radius", 0.6}}, "shape.radius: a disc of radius 0.6 m");
  refused({{"type", "polygon"}, {"points", {{0.1, 0.1}, {0.9, 0.9}, {0.9, 0.1}, {0.1, 0.9}}}}, "crosses itself");
  refused({{"type", "polygon"}, {"points", {{0.1, 0.1}, {0.9, 0.11}, {0.1, 0.12}}}}, "holds no whole cell");
  refused({{"type", "ellipse"}, {"radii", {0.3, 0.2}}, {"radius", 0.1}}, "shape.radius: only a disc");
  refused({{"type", "rectangle"}, {"radius", 0.1}}, "shape.radius: a rectangle (the whole lattice) has none");
  json necked = json::array();
  for (const Eigen::Vector2d& p : test::necked_outline()) necked.push_back({p.x(), p.y()});
  refused({{"type", "polygon"}, {"points", necked}}, "more than one piece");
  EXPECT_TRUE(world->take_topology_changes().changed.empty());
  // The schema refuses what is not an outline at all.
  EXPECT_TRUE(
      protocol::check_object(json{{"type", "reset"}, {"shape", {{"type", "star"}}}}, *protocol::find_message("reset")));
  EXPECT_TRUE(
      protocol::check_object(json{{"type", "reset"}, {"shape", {{"type", "polygon"}, {"points", {{0, 0}, {1, 1}}}}}},
                             *protocol::find_message("reset")));
  // Back to the whole lattice: a new topology without vertices, and every particle again.
  ASSERT_FALSE(world->apply(command({{"type", "reset"}, {"cloth", 0}, {"shape", {{"type", "rectangle"}}}})).error);
  const auto whole = world->take_topology_changes().changed;
  ASSERT_EQ(whole.size(), 1u);
  EXPECT_FALSE(json::parse(whole[0].second).contains("vertices"));
  EXPECT_EQ(sim.model(0).present_count(), 21 * 21);
}

TEST(ServedWorld, TurningEdgesAndSpinningObstaclesAreSetAndBadOnesRefused) {
  auto world = world_with(hanging_scene("none"));
  const json edges = json::array({{{"edge", "left"}, {"angular_velocity", {3.0, 0, 0}}, {"angle", 6.0}},
                                  {{"edge", "top"}}});
  ASSERT_FALSE(world->apply(command({{"type", "reset"}, {"cloth", 0}, {"edge_pins", edges}})).error);
  const json cloth = world->state_json(world->frame())["cloths"][0];
  EXPECT_EQ(cloth["edge_pins"][0]["angle"], 6.0);
  EXPECT_EQ(cloth["edge_pins"][1]["angular_velocity"], json::array({0.0, 0.0, 0.0}));
  EXPECT_EQ(world->simulation().pins(0).size(), 16u + 15u);  // the left column and the top row share a corner
  EXPECT_EQ(cloth["pinned"][0]["angular_velocity"], json::array({3.0, 0.0, 0.0}));
  const std::size_t pins = world->simulation().pins(0).size();
  for (const json& bad : {json{{"edge", "middle"}}, json{{"edge", "left"}, {"angular_velocity", {0, 2e3, 0}}},
                          json{{"edge", "left"}, {"angle", -1.0}}, json{{"angular_velocity", {1, 0, 0}}}}) {
    SCOPED_TRACE(bad.dump());
    const protocol::CheckResult checked =
        protocol::check_message(json{{"type", "reset"}, {"cloth", 0}, {"edge_pins", {bad}}}.dump());
    ASSERT_FALSE(checked.command);
    EXPECT_NE(checked.error.field.find("edge_pins[0]"), std::string::npos) << checked.error.field;
  }
  EXPECT_EQ(world->simulation().pins(0).size(), pins);

  const Applied added = world->apply(
      command({{"type", "add_obstacle"}, {"shape", "sphere"}, {"angular_velocity", {0, 12.5, 0}}}));
  ASSERT_FALSE(added.error);
  EXPECT_EQ(world->state_json(world->frame())["obstacles"][0]["angular_velocity"], json::array({0.0, 12.5, 0.0}));
  const protocol::CheckResult spin = protocol::check_message(
      json{{"type", "update_obstacle"}, {"obstacle", 0}, {"angular_velocity", {0, 1e9, 0}}}.dump());
  ASSERT_FALSE(spin.command);
  EXPECT_NE(spin.error.field.find("angular_velocity"), std::string::npos) << spin.error.field;
  EXPECT_EQ(world->simulation().obstacle(0).angular_velocity, Vec3(0.0, 12.5, 0.0));
}

TEST(ServedWorld, PinsHoldGrabsDragAndBadParticlesAreRefused) {
  auto world = world_with(hanging_scene("none"));
  Simulation& sim = world->simulation();
  ASSERT_FALSE(world->apply(command({{"type", "pin"}, {"cloth", 0}, {"i", 0}, {"j", 15}})).error);
  ASSERT_FALSE(
      world->apply(command({{"type", "pin"}, {"cloth", 0}, {"particle", 255}, {"position", {0.6, 1.0, 0}}})).error);
  advance(*world, 30);
  EXPECT_EQ(Vec3(sim.positions(0).row(240).transpose()), Vec3(-0.5, 1.0, 0.0));
  EXPECT_EQ(Vec3(sim.positions(0).row(255).transpose()), Vec3(0.6, 1.0, 0.0));

  expect_error(world->apply(command({{"type", "pin"}, {"cloth", 0}, {"particle", 256}})), code::out_of_range);
  expect_error(world->apply(command({{"type", "pin"}, {"cloth", 0}, {"i", 16}, {"j", 0}})), code::out_of_range);
  expect_error(world->apply(command({{"type", "pin"}, {"cloth", 0}, {"i", 1}})), code::missing_field);
  expect_error(world->apply(command({{"type", "pin"}, {"cloth", 0}})), code::invalid_argument);
  expect_error(world->apply(command({{"type", "pin"}, {"cloth", 0}, {"particle", 1}, {"preset", "nail"}})),
               code::invalid_argument);
  expect_error(world->apply(command({{"type", "unpin"}, {"cloth", 0}, {"particle", 3}})), code::invalid_argument);
  expect_error(world->apply(command({{"type", "release"}, {"cloth", 0}, {"particle", 3}})), code::invalid_argument);
  expect_error(world->apply(command({{"type", "grab"}, {"cloth", 0}, {"particle", 240}, {"target", {0, 0, 0}}})),
               code::invalid_argument);
  expect_error(world->apply(command({{"type", "grab"}, {"cloth", 7}, {"particle", 0}, {"target", {0, 0, 0}}})),
               code::unknown_cloth);
  EXPECT_EQ(sim.pins(0).size(), 2u);

  // A grab drags the bottom corner towards its target.
  const Vec3 target(0.2, 0.4, 0.5);
  const Applied grab =
      world->apply(command({{"type", "grab"}, {"cloth", 0}, {"i", 15}, {"j", 0}, {"target", {0.2, 0.4, 0.5}}}));
  ASSERT_FALSE(grab.error);
  EXPECT_EQ(grab.reply["particle"], 15);
  const double before = (Vec3(sim.positions(0).row(15).transpose()) - target).norm();
  advance(*world, 30);
  EXPECT_LT((Vec3(sim.positions(0).row(15).transpose()) - target).norm(), 0.1 * before);
  ASSERT_FALSE(world->apply(command({{"type", "release"}, {"cloth", 0}, {"particle", 15}})).error);
  ASSERT_FALSE(world->apply(command({{"type", "unpin"}, {"cloth", 0}, {"all", true}})).error);
  EXPECT_TRUE(sim.pins(0).empty());
  EXPECT_EQ(world->state_json(world->frame())["cloths"][0]["pins"], "none");
}

TEST(ServedWorld, ObstaclesAreAddedChangedAndRemoved) {
  auto world = world_with(hanging_scene());
  const Applied add = world->apply(command({{"type", "add_obstacle"},
                                            {"shape", "box"},
                                            {"center", {0, 0.5, 0.3}},
                                            {"orientation", {0, 0, 0.7071068, 0.7071068}}}));
  ASSERT_FALSE(add.error);
  const int id = add.reply["obstacle"];
  const Obstacle& box = world->simulation().obstacle(id);
  EXPECT_NEAR(box.rotation(1, 0), 1.0, 1e-6);  // local x turned onto world y
  const json state = world->state_json(world->frame());
  EXPECT_NEAR(state["obstacles"][0]["orientation"][2].get<double>(), 0.7071068, 1e-6);

  expect_error(
      world->apply(command(
          {{"type", "update_obstacle"}, {"obstacle", id}, {"static_friction", 0.1}, {"kinetic_friction", 0.3}})),
      code::out_of_range);  // mu_k > mu_s
  EXPECT_EQ(world->simulation().obstacle(id).contact.static_friction, 0.5);
  ASSERT_FALSE(world->apply(command({{"type", "update_obstacle"}, {"obstacle", id}, {"velocity", {1, 0, 0}}})).error);
  advance(*world, 60);
  EXPECT_NEAR(world->simulation().obstacle(id).center.x(), 1.0, 1e-9);
  expect_error(world->apply(command({{"type", "update_obstacle"}, {"obstacle", id + 1}, {"radius", 1}})),
               code::unknown_obstacle);
  ASSERT_FALSE(world->apply(command({{"type", "remove_obstacle"}, {"obstacle", id}})).error);
  expect_error(world->apply(command({{"type", "remove_obstacle"}, {"obstacle", id}})), code::unknown_obstacle);
}

TEST(ServedWorld, ParticleLimitRefusesWholeChangesAndKeepsTheWorld) {
  auto world = world_with({{"cloths", json::array({{{"nx", 10}, {"ny", 10}}, {{"nx", 10}, {"ny", 10}}})}}, 300);
  expect_error(world->apply(command({{"type", "add_cloth"}, {"nx", 11}, {"ny", 10}})), code::too_many_particles);
  // Growing both cloths to 20 x 16 particles is 640 > 300: neither changes.
  expect_error(world->apply(command({{"type", "reset"}, {"nx", 20}, {"ny", 16}})), code::too_many_particles);
  EXPECT_EQ(world->simulation().model(0).nx, 10);
  EXPECT_EQ(world->simulation().model(1).nx, 10);
  const Applied add = world->apply(command({{"type", "add_cloth"}, {"nx", 10}, {"ny", 10}}));
  ASSERT_FALSE(add.error);
  EXPECT_EQ(add.reply["cloth"], 2);
  const Applied scene =
      world->apply(command({{"type", "load_scene"}, {"scene", {{"cloths", json::array({{{"nx", 20}, {"ny", 20}}})}}}}));
  expect_error(scene, code::too_many_particles);
  EXPECT_EQ(world->particle_count(), 300);
  expect_error(world->apply(command({{"type", "remove_cloth"}, {"cloth", 9}})), code::unknown_cloth);
}

TEST(ServedWorld, ScenesLoadByNameOnlyFromTheSceneDirectory) {
  auto world = world_with(hanging_scene());
  const Applied a = world->apply(command({{"type", "load_scene"}, {"name", "materials"}}));
  ASSERT_FALSE(a.error) << a.error->message;
  EXPECT_EQ(world->simulation().cloth_ids().size(), 4u);
  EXPECT_EQ(world->state_json(world->frame())["cloths"][1]["name"], "silk");
  for (const char* name : {"../scenes/nail", "nothing", "/etc/passwd"})
    expect_error(world->apply(command({{"type", "load_scene"}, {"name", name}})), code::unknown_scene);
  expect_error(world->apply(command({{"type", "load_scene"}})), code::invalid_argument);
  EXPECT_EQ(world->simulation().cloth_ids().size(), 4u);
}

TEST(ServedWorld, SnapshotRestoreContinuesBitForBit) {
  auto world = world_with({{"cloths", json::array({{{"nx", 12}, {"ny", 12}, {"pins", "top_corners"}}})},
                           {"obstacles", json::array({{{"shape", "sphere"}, {"center", {0, 0.2, 0.1}}}})}});
  advance(*world, 10);
  ASSERT_FALSE(world->apply(command({{"type", "snapshot"}, {"name", "a"}})).error);
  advance(*world, 20);
  const std::uint64_t first = test::state_hash(world->simulation());
  world->apply(command({{"type", "reset"}, {"nx", 5}}));  // change the world in between
  ASSERT_FALSE(world->apply(command({{"type", "restore"}, {"name", "a"}})).error);
  EXPECT_EQ(world->simulation().model(0).nx, 12);
  advance(*world, 20);
  EXPECT_EQ(test::state_hash(world->simulation()), first);
  expect_error(world->apply(command({{"type", "restore"}, {"name", "b"}})), code::unknown_snapshot);
  for (int k = 1; k < static_cast<int>(kMaxSnapshots); ++k)
    ASSERT_FALSE(world->apply(command({{"type", "snapshot"}, {"name", std::to_string(k)}})).error);
  expect_error(world->apply(command({{"type", "snapshot"}, {"name", "one too many"}})), code::out_of_range);
  EXPECT_FALSE(world->apply(command({{"type", "snapshot"}, {"name", "a"}})).error);  // replacing is fine
}

TEST(ServedWorld, StepRunsTheGivenFramesThenPauses) {
  auto world = world_with(hanging_scene());
  world->apply(command({{"type", "pause"}}));
  EXPECT_FALSE(world->running());
  const Applied a = world->apply(command({{"type", "step"}, {"frames", 3}}));
  EXPECT_EQ(a.reply["last_frame"], world->frame() + 3);
  int frames = 0;
  while (world->running()) {
    world->advance(kFrame);
    ++frames;
  }
  EXPECT_EQ(frames, 3);
  EXPECT_NEAR(world->simulation().time(), 3 * kFrame, 1e-12);
  world->apply(command({{"type", "resume"}}));
  EXPECT_TRUE(world->running());
}

TEST(ServedWorld, FramesLeaveOutSleepingClothsUntilSomethingWakesThem) {
  auto world = world_with({{"cloths", json::array({{{"nx", 8}, {"ny", 8}, {"pins", "top_edge"}, {"damping", 0.01}}})}});
  world->advance(kFrame);
  EXPECT_EQ(world->frame_cloths().size(), 1u);
  int frames = 0;
  while (!world->frame_cloths().empty() && frames < 600) {
    world->advance(kFrame);
    ++frames;
  }
  ASSERT_LT(frames, 600) << "the hanging cloth should come to rest and sleep";
  EXPECT_TRUE(world->simulation().asleep(0));
  world->apply(command({{"type", "set_params"}, {"gravity", {0, -9.8, 1}}}));
  world->advance(kFrame);
  ASSERT_EQ(world->frame_cloths().size(), 1u);
  EXPECT_FALSE(world->simulation().asleep(0));
}

TEST(ServedWorld, DivergenceIsReportedRestoredAndPauses) {
  auto world = world_with(hanging_scene("top_corners"));
  ASSERT_FALSE(
      world
          ->apply(command({{"type", "set_integrator"}, {"method", "explicit_euler"}, {"dt", 0.01}, {"auto_dt", false}}))
          .error);
  std::vector<DivergenceReport> diverged;
  for (int f = 0; f < 120 && diverged.empty(); ++f) diverged = world->advance(kFrame);
  ASSERT_EQ(diverged.size(), 1u);
  EXPECT_EQ(diverged[0].cloth, 0);
  EXPECT_EQ(diverged[0].count, 1);
  EXPECT_FALSE(diverged[0].reason.empty()) << "the reason is kept from before the cloth was put back";
  EXPECT_TRUE(world->paused());
  EXPECT_TRUE(world->simulation().positions(0).allFinite());
  EXPECT_FALSE(world->simulation().health(0).diverged);
  EXPECT_EQ(world->simulation().health(0).divergence_count, 1);
  EXPECT_EQ(world->state_json(world->frame())["cloths"][0]["divergence_count"], 1);
  ASSERT_EQ(world->frame_cloths().size(), 1u);
  EXPECT_EQ(world->frame_cloths()[0].flags & protocol::kFlagDiverged, protocol::kFlagDiverged);
}

// Both models: a cloth that names nothing is the canvas fabric (its fabric object names the
// preset); one that names a material is the seed's per-spring model. Either object, less its
// read-only fields, is a valid reset command that rebuilds the same cloth.
TEST(ServedWorld, StateMessageCarriesEveryParameter) {
  json scene = hanging_scene();
  scene["cloths"].push_back({{"nx", 8}, {"ny", 8}, {"material", "silk"}, {"origin", {0.0, 0.0, 1.0}}});
  auto world = world_with(scene);
  const json state = world->state_json(world->frame());
  EXPECT_EQ(state["type"], "state");
  EXPECT_EQ(state["integrator"]["method"], "rk4");
  EXPECT_EQ(state["integrator"]["substeps"], "auto");
  for (const char* field :
       {"id", "material", "width", "height", "nx", "ny", "shape", "particles", "origin", "u_axis", "v_axis",
        "particle_mass", "gravity", "damping", "wind", "pins", "pinned", "divergence_count", "lattice"}) {
    EXPECT_TRUE(state["cloths"][0].contains(field)) << field;
    EXPECT_TRUE(state["cloths"][1].contains(field)) << field;
  }
  EXPECT_EQ(state["cloths"][0]["fabric"]["preset"], "canvas");
  EXPECT_EQ(state["cloths"][0]["fabric"]["bending_u"], fabric_preset("canvas")->bending_u);
  for (const char* field : {"structural", "shear", "flex"}) {
    EXPECT_FALSE(state["cloths"][0].contains(field)) << field;
    EXPECT_TRUE(state["cloths"][1].contains(field)) << field;
  }
  EXPECT_FALSE(state["cloths"][1].contains("fabric"));
  EXPECT_EQ(state["cloths"][1]["material"], "silk");
  EXPECT_EQ(state["cloths"][0]["pinned"].size(), 16u);
  for (int id : {0, 1}) {
    json reset = state["cloths"][id];
    for (const char* field : {"id", "pinned", "divergence_count", "lattice", "particles"}) reset.erase(field);
    if (reset["material"] == "custom") reset.erase("material");
    reset["type"] = "reset";
    reset["cloth"] = id;
    const protocol::CheckResult checked = protocol::check_message(reset.dump());
    ASSERT_TRUE(checked.command) << checked.error.message;
    const ClothModel before = world->simulation().model(id);
    ASSERT_FALSE(world->apply(*checked.command).error);
    EXPECT_EQ(world->simulation().model(id).mass, before.mass) << id;
    for (int f = 0; f < kSpringFamilies; ++f) EXPECT_EQ(world->simulation().model(id).springs[f].stiffness, before.springs[f].stiffness);
    EXPECT_EQ(world->simulation().model(id).bending[1].stiffness, before.bending[1].stiffness) << id;
    const json after = world->state_json(world->frame())["cloths"][id];
    EXPECT_EQ(after.value("fabric", json()), state["cloths"][id].value("fabric", json())) << id;
  }
}

TEST(ShippedScenes, EveryOneLoadsAndRunsWithoutDiverging) {
  ServedWorld world(WorldLimits{1L << 20, test::protocol_path("scenes")});
  const std::vector<std::string> names = world.scene_names();
  for (const char* expected : {"nail", "materials", "box", "sphere", "slide", "flag"})
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected;
  for (const std::string& name : names) {
    SCOPED_TRACE(name);
    ASSERT_FALSE(world.load_scene_file(test::protocol_path("scenes/" + name + ".json"))) << name;
    for (int f = 0; f < 60; ++f) ASSERT_TRUE(world.advance(kFrame).empty());
    // Rubber stretches by tens of percent while it swings; nothing should double in length.
    for (ClothId id : world.simulation().cloth_ids()) EXPECT_LT(world.simulation().max_strain(id), 1.0);
  }
}

TEST(ShippedScenes, ClothDroppedOnTheSphereRestsOnItWithoutPenetrating) {
  ServedWorld world(WorldLimits{});
  ASSERT_FALSE(world.load_scene_file(test::protocol_path("scenes/sphere.json")));
  for (int f = 0; f < 120; ++f) world.advance(kFrame);
  const Obstacle& sphere = world.simulation().obstacle(0);
  const Field3& x = world.simulation().positions(0);
  double deepest = 0, highest = -1;
  for (Eigen::Index k = 0; k < x.rows(); ++k) {
    const Vec3 p = x.row(k).transpose();
    deepest = std::max(deepest, sphere.radius - (p - sphere.center).norm());
    highest = std::max(highest, p.y());
  }
  EXPECT_LT(deepest, 2e-3) << "m inside the sphere";
  EXPECT_GT(highest, sphere.center.y() + sphere.radius - 0.01) << "the cloth should rest on top of the sphere";
  EXPECT_LT(highest, sphere.center.y() + sphere.radius + 0.05);
}

}  // namespace
}  // namespace drape
