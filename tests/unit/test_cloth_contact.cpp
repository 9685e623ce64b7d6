// Contact between cloth surfaces: a cloth never passes through itself or another cloth, at any
// speed, with any method and thread count; layers rest at their thickness and obey Coulomb's
// law; every claim is checked with the exact intersection count.

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "drape/core/scenes.hpp"
#include "intersections.hpp"
#include "test_support.hpp"
#include "thread_pool.hpp"

namespace drape {
namespace {

// A flat n x n cloth of side `size` in the plane y = height, rows along -z.
ClothSpec horizontal(int n, double size, double height, double thickness) {
  ClothSpec spec;
  spec.nx = spec.ny = n;
  spec.width = spec.height = size;
  spec.origin = {-0.5 * size, height, 0.5 * size};
  spec.u_axis = {1.0, 0.0, 0.0};
  spec.v_axis = {0.0, 0.0, -1.0};
  spec.thickness = thickness;
  return spec;
}

void pin_everything(Simulation& sim, ClothId id) {
  std::vector<int> all(sim.model(id).particle_count());
  std::iota(all.begin(), all.end(), 0);
  sim.pin_at_rest(id, all);
}

double lowest(const Field3& x) { return x.col(1).minCoeff(); }

// A 2 x 2 cloth of 1 cm (a small body of four particles) dropped flat at speed u onto a pinned
// 16 x 16 patch; thicknesses 1 mm, so the two come to rest 1 mm apart.
TEST(ClothContact, DroppedPatchRestsAtTheThicknessAtAnySpeed) {
  for (double speed : {0.5, 5.0, 20.0}) {
    Simulation sim;
    sim.set_sleep(SleepSettings{false});
    const ClothId floor = sim.add_cloth(horizontal(16, 0.5, 0.0, 1e-3));
    pin_everything(sim, floor);
    ClothSpec body = horizontal(2, 0.01, 0.05, 1e-3);
    body.origin = {0.013, 0.05, 0.011};  // over the middle of a cell, off the lattice's lines
    body.particle_mass = 1e-3;
    const ClothId drop = sim.add_cloth(body);
    Field3 v = Field3::Zero(4, 3);
    v.col(1).setConstant(-speed);
    sim.set_state(drop, sim.positions(drop), v);
    double lowest_seen = 1.0;
    for (int frame = 0; frame < 120; ++frame) {
      sim.advance(1.0 / 60.0);
      ASSERT_FALSE(sim.health(drop).diverged) << sim.health(drop).reason;
      lowest_seen = std::min(lowest_seen, lowest(sim.positions(drop)));
      ASSERT_EQ(check_intersections(surfaces_of(sim)).intersecting_pairs, 0) << speed << " m/s, frame " << frame;
    }
    EXPECT_GT(lowest_seen, 0.0) << speed << " m/s: the body went through";
    // At rest on the patch, 1 mm (the mean thickness) above it, to within a tenth of it.
    EXPECT_NEAR(lowest(sim.positions(drop)), 1e-3, 1e-4) << speed << " m/s";
    EXPECT_LT(sim.velocities(drop).matrix().norm(), 1e-3) << speed << " m/s";
  }
}

// A 12 x 12 cloth of 20 cm lying on a pinned patch tilted by theta about the z axis: it sticks
// below tan theta = mu_s and slides down the slope with a = g (sin theta - mu_k cos theta) above.
double slide_acceleration(double theta, double mu_s, double mu_k) {
  Simulation sim;
  sim.set_sleep(SleepSettings{false});
  ClothContact contact;
  contact.static_friction = mu_s;
  contact.kinetic_friction = mu_k;
  sim.set_cloth_contact(contact);
  const Vec3 down_slope(-std::cos(theta), -std::sin(theta), 0.0);  // unit, in the slope
  const Vec3 across(0.0, 0.0, -1.0);
  const Vec3 normal = down_slope.cross(across).normalized() * -1.0;  // up, out of the slope
  ClothSpec slope;
  slope.nx = slope.ny = 24;
  slope.width = slope.height = 1.0;
  slope.u_axis = -down_slope;
  slope.v_axis = across;
  slope.origin = Vec3(0.0, 0.0, 0.5) - 0.5 * slope.u_axis;
  slope.thickness = 4e-3;
  const ClothId lower = sim.add_cloth(slope);
  pin_everything(sim, lower);
  ClothSpec sheet = slope;
  sheet.nx = sheet.ny = 12;
  sheet.width = sheet.height = 0.2;
  sheet.thickness = 4e-3;
  sheet.origin = Vec3(0.0, 0.0, 0.1) - 0.1 * slope.u_axis + 4e-3 * normal;  // resting at the thickness
  sheet.material = *material_preset("canvas");
  const ClothId upper = sim.add_cloth(sheet);
  const auto centre = [&] { return Vec3(sim.positions(upper).colwise().mean().matrix().transpose()); };
  // Settle for 0.1 s, then measure the distance slid over the next 0.3 s.
  test::run_frames(sim, 6, 1.0 / 60.0);
  const Vec3 start = centre();
  const double v0 = Vec3(sim.velocities(upper).colwise().mean().matrix().transpose()).dot(down_slope);
  test::run_frames(sim, 18, 1.0 / 60.0);
  EXPECT_FALSE(sim.health(upper).diverged) << sim.health(upper).reason;
  EXPECT_EQ(check_intersections(surfaces_of(sim)).intersecting_pairs, 0);
  const double t = 0.3;
  const double s = (centre() - start).dot(down_slope);
  return 2.0 * (s - v0 * t) / (t * t);  // s = v0 t + a t^2 / 2
}

TEST(ClothContact, LayersStickBelowTheFrictionAngleAndSlideAboveIt) {
  const double g = 9.8, mu_s = 0.5, mu_k = 0.3;
  // tan(0.4) = 0.42 < mu_s: sticks.
  EXPECT_NEAR(slide_acceleration(0.4, mu_s, mu_k), 0.0, 0.02);
  // tan(0.7) = 0.84 > mu_s: slides with g (sin - mu_k cos) = 4.06 m/s^2.
  const double theta = 0.7;
  const double expected = g * (std::sin(theta) - mu_k * std::cos(theta));
  EXPECT_NEAR(slide_acceleration(theta, mu_s, mu_k), expected, 0.05 * expected);
}

// Two cloths dropped onto the ground one above the other: they come to rest in two layers, apart
// by their thickness, never intersecting.
TEST(ClothContact, StackedClothsStaySeparated) {
  Simulation sim;
  Obstacle ground;
  ground.shape = ObstacleShape::plane;
  ground.center = Vec3::Zero();
  sim.add_obstacle(ground);
  const ClothId a = sim.add_cloth(horizontal(16, 0.5, 0.02, 5e-3));
  ClothSpec top = horizontal(16, 0.4, 0.06, 5e-3);
  top.origin.x() += 0.01;
  const ClothId b = sim.add_cloth(top);
  double closest = 1e300;
  for (int frame = 0; frame < 90; ++frame) {
    sim.advance(1.0 / 60.0);
    const IntersectionReport r = check_intersections(surfaces_of(sim));
    ASSERT_EQ(r.intersecting_pairs, 0) << "frame " << frame;
    closest = std::min(closest, r.min_distance_ratio);
  }
  EXPECT_GE(closest, 0.5);
  EXPECT_FALSE(sim.health(a).diverged || sim.health(b).diverged);
  // The upper layer lies one thickness (5 mm) above the lower one, which lies on the ground.
  EXPECT_NEAR(sim.positions(a).col(1).mean(), 0.0, 1e-3);
  EXPECT_NEAR(sim.positions(b).col(1).mean(), 5e-3, 1.5e-3);
  EXPECT_GT(sim.contact_stats(b).contacts, 0u);
}

// Two layers lying on the ground, one a thickness above the other, and the contact passes each
// frame takes: touching, one per step, with contact intervals or without; a layer thrown down at
// 3 m/s gets passes close enough for it to close by at most half a spacing per pass until it
// lands.
struct Layers {
  Simulation sim;
  ClothId lower = 0, upper = 0;
  explicit Layers(bool intervals, double upper_speed = 0.0) {
    sim.set_sleep(SleepSettings{false});
    Skips skips;
    skips.contact_intervals = intervals;
    sim.set_skips(skips);
    Obstacle ground;
    ground.shape = ObstacleShape::plane;
    ground.center = Vec3::Zero();
    sim.add_obstacle(ground);
    lower = sim.add_cloth(horizontal(16, 0.5, 0.0, 5e-3));
    upper = sim.add_cloth(horizontal(16, 0.4, upper_speed > 0.0 ? 0.1 : 5.2e-3, 5e-3));
    if (upper_speed > 0.0) {
      Field3 v = Field3::Zero(sim.model(upper).particle_count(), 3);
      v.col(1).setConstant(-upper_speed);
      sim.set_state(upper, sim.positions(upper), v);
    }
  }
  // Frames advanced, each checked exactly; returns the passes and steps they took.
  std::pair<std::uint64_t, std::uint64_t> advance(int frames, double* closest = nullptr) {
    sim.reset_counters();
    for (int frame = 0; frame < frames; ++frame) {
      sim.advance(1.0 / 60.0);
      const IntersectionReport r = check_intersections(surfaces_of(sim));
      EXPECT_EQ(r.intersecting_pairs, 0) << "frame " << frame;
      if (closest) *closest = std::min(*closest, r.min_distance_ratio);
    }
    return {sim.counters().contact_passes, sim.counters().steps / 2};  // steps of each of the two cloths
  }
};

TEST(ClothContact, LayersAtRestTakeOnePassPerStep) {
  Layers with(true), without(false);
  // The first frame is one interval (the layers are still and 0.2 mm beyond their thickness);
  // its pass finds them within it, and from then on every step has its pass.
  EXPECT_EQ(with.advance(1).first, 1u);
  const auto [passes, steps] = with.advance(30);
  EXPECT_GT(steps, 30u * 4u) << "the frames have several steps each";
  EXPECT_EQ(passes, steps) << "touching: one pass per step";
  const auto [passes_off, steps_off] = without.advance(30);
  EXPECT_EQ(passes_off, steps_off) << "one pass per step";
  // Both keep the upper layer on the lower one, at the thickness, within a tenth of it.
  for (const Layers* layers : {&with, &without}) {
    EXPECT_NEAR(layers->sim.positions(layers->upper).col(1).mean(), 5e-3, 5e-4);
    EXPECT_NEAR(layers->sim.positions(layers->lower).col(1).mean(), 0.0, 5e-4);
  }
}

TEST(ClothContact, AFallingLayerTakesAPassPerHalfSpacingOfApproach) {
  Layers layers(true, 3.0);
  double closest = 1e300;
  // The first frame, before the layers meet: the upper layer falls at 3 m/s and faster, so each
  // interval lasts at most (sqrt(v^2 + g s / 2) - v) / g, with s the smaller spacing (0.4 / 15
  // m), or one step where that is shorter than a step.
  const auto [passes, steps] = layers.advance(1, &closest);
  const double spacing = 0.4 / 15.0, g = 9.81, v = 3.0, frame = 1.0 / 60.0;
  const double longest = std::max((std::sqrt(v * v + g * 0.5 * spacing) - v) / g, frame / static_cast<double>(steps));
  EXPECT_GE(static_cast<double>(passes), std::floor(frame / longest));
  EXPECT_LT(passes, steps) << "fewer passes than steps";
  layers.advance(10, &closest);  // it lands and comes to rest on the lower one
  EXPECT_GE(closest, 0.5);
}

// A clock that advances by one millisecond each time it is read.
class TickingClock final : public Clock {
 public:
  double seconds() const override { return 1e-3 * static_cast<double>(++m_reads); }

 private:
  mutable long m_reads = 0;
};

// The contact passes are timed by the clock the application passes (two reads a pass, so one
// tick each here), their time shared between the two layers by their particles (equal), and
// nothing else changes: the same bits as without a clock.
TEST(ClothContact, ContactPassesAreTimedByTheGivenClockAndChangeNothing) {
  TickingClock clock;
  Layers timed(true, 2.0), untimed(true, 2.0);
  timed.sim.set_clock(&clock);
  const auto [passes, steps] = timed.advance(3);
  untimed.advance(3);
  EXPECT_DOUBLE_EQ(timed.sim.counters().contact_seconds, 1e-3 * static_cast<double>(passes));
  EXPECT_EQ(untimed.sim.counters().contact_seconds, 0.0);
  EXPECT_EQ(untimed.sim.contact_stats(untimed.upper).seconds, 0.0);
  // The last frame's passes, half to each layer.
  const double last_frame = timed.sim.contact_stats(timed.lower).seconds;
  EXPECT_GT(last_frame, 0.0);
  EXPECT_DOUBLE_EQ(timed.sim.contact_stats(timed.upper).seconds, last_frame);
  EXPECT_LE(2.0 * last_frame, timed.sim.counters().contact_seconds);
  for (ClothId id : {timed.lower, timed.upper}) {
    EXPECT_TRUE((timed.sim.positions(id) == untimed.sim.positions(id)).all());
    EXPECT_TRUE((timed.sim.velocities(id) == untimed.sim.velocities(id)).all());
  }
}

// A layer dropped onto another comes to rest on it: two seconds after landing the RMS speed of
// either is below 1 mm/s, and it stays below from then on (no jitter), with the upper layer at
// the thickness. On the ground and draped over a box's edge (the layers' flaps hang down its
// sides, where the layers meet at an angle).
double rms_speed(const Simulation& sim, ClothId id) {
  return std::sqrt(sim.velocities(id).square().rowwise().sum().mean());
}
TEST(ClothContact, ALayerDroppedOnAnotherComesToRest) {
  Layers layers(true, 2.0);
  layers.advance(10);  // lands within 0.1 s (from 0.1 m at 2 m/s)
  layers.advance(120);
  double fastest = 0.0;
  for (int frame = 0; frame < 30; ++frame) {
    layers.advance(1);
    fastest = std::max({fastest, rms_speed(layers.sim, layers.lower), rms_speed(layers.sim, layers.upper)});
  }
  EXPECT_LT(fastest, 1e-3) << "m/s, RMS";
  EXPECT_NEAR(layers.sim.positions(layers.upper).col(1).mean(), 5e-3, 5e-4);
}

// The response does not press a layer into the ground it lies on: held particles keep their
// height, and the upper layer is lifted instead (the lower cloth stays on the plane y = 0).
TEST(ClothContact, LayersOnTheGroundAreLiftedFromBelowNotPressedIntoIt) {
  Layers layers(true, 2.0);
  layers.advance(40);
  EXPECT_GE(lowest(layers.sim.positions(layers.lower)), -1e-4);
  EXPECT_NEAR(layers.sim.positions(layers.upper).col(1).mean(), 5e-3, 1e-3);
}

// A strip folded in two on the ground (its upper half laid back over the lower one around a
// crease of radius R), pressed by a heavy sphere, for 2000 steps.
TEST(ClothContact, FoldedClothUnderAWeightNeverIntersectsItself) {
  Simulation sim;
  sim.set_sleep(SleepSettings{false});
  ClothSpec spec = horizontal(12, 0.3, 0.0, 4e-3);
  spec.ny = 40;
  spec.height = 0.6;  // along the strip; rows 1.54 cm apart
  spec.pins = PinPreset::none;
  spec.material = *material_preset("silk");
  const ClothId id = sim.add_cloth(spec);
  const ClothModel& m = sim.model(id);
  const double spacing = m.cell_v, radius = 3.0 * spec.thickness.value(), y0 = spec.thickness.value();
  const double half = 0.5 * spacing * (m.ny - 1) - 0.5 * kPi * radius;  // each layer's length
  Field3 x = sim.positions(id);
  for (int j = 0; j < m.ny; ++j) {
    const double u = j * spacing;  // arclength along the strip
    double z, y;
    if (u < half) {
      z = u, y = y0;
    } else if (u < half + kPi * radius) {
      const double phi = (u - half) / radius;
      z = half + radius * std::sin(phi), y = y0 + radius - radius * std::cos(phi);
    } else {
      z = half - (u - half - kPi * radius), y = y0 + 2.0 * radius;
    }
    for (int i = 0; i < m.nx; ++i) {
      x(m.index(i, j), 1) = y;
      x(m.index(i, j), 2) = 0.25 - z;
    }
  }
  sim.set_state(id, x, Field3::Zero(x.rows(), 3));
  ASSERT_EQ(check_intersections(surfaces_of(sim)).intersecting_pairs, 0);
  Obstacle ground;
  ground.shape = ObstacleShape::plane;
  ground.center = Vec3::Zero();
  sim.add_obstacle(ground);
  Obstacle weight;
  weight.shape = ObstacleShape::sphere;
  weight.radius = 0.1;
  weight.center = {0.0, y0 + 2.0 * radius + 0.1 - 2e-3, 0.25 - 0.5 * half};  // 2 mm into the top layer
  sim.add_obstacle(weight);
  Stepping stepping;
  stepping.substeps = 20;
  sim.set_stepping(stepping);
  double closest = 1e300;
  for (int frame = 0; frame < 100; ++frame) {  // 2000 steps
    sim.advance(1.0 / 60.0);
    ASSERT_FALSE(sim.health(id).diverged) << sim.health(id).reason;
    const IntersectionReport r = check_intersections(surfaces_of(sim));
    ASSERT_EQ(r.intersecting_pairs, 0) << "frame " << frame;
    closest = std::min(closest, r.min_distance_ratio);
  }
  EXPECT_GE(closest, 0.5);
  EXPECT_GT(sim.contact_stats(id).contacts, 0u);
}

// A busy contact scene: a cloth dropped onto a pinned one over a sphere, folding onto itself.
std::uint64_t contact_scene(Method method, Executor* executor, bool round_trip) {
  Simulation sim;
  sim.set_sleep(SleepSettings{false});
  sim.set_executor(executor, 0);
  const ClothId lower = sim.add_cloth(horizontal(14, 0.6, 0.0, 6e-3));
  sim.set_pin_preset(lower, PinPreset::top_edge);
  ClothSpec upper = horizontal(12, 0.5, 0.08, 6e-3);
  upper.origin += Vec3(0.03, 0.0, -0.02);
  upper.material = *material_preset("silk");
  sim.add_cloth(upper);
  Obstacle ball;
  ball.shape = ObstacleShape::sphere;
  ball.center = {0.05, -0.16, 0.0};
  ball.radius = 0.15;
  sim.add_obstacle(ball);
  Stepping stepping;
  stepping.method = method;
  stepping.tolerance = 1e-5;
  sim.set_stepping(stepping);
  for (int frame = 0; frame < 40; ++frame) {
    if (round_trip && frame == 25) sim.restore(*sim.snapshot());
    sim.advance(1.0 / 60.0);
  }
  for (ClothId id : sim.cloth_ids()) EXPECT_FALSE(sim.health(id).diverged) << sim.health(id).reason;
  EXPECT_EQ(check_intersections(surfaces_of(sim)).intersecting_pairs, 0) << method_name(method);
  return test::state_hash(sim);
}

// Golden hashes of the scene above, per method: a change to the numerics of contact that alters
// any bit must update them deliberately.
const test::Golden kContactGolden[] = {
    {Method::rk4, 0x33c02fca913064fdull},
    {Method::velocity_verlet, 0x5422bc339327631cull},
    {Method::symplectic_euler, 0xbef4ab6253919989ull},
    {Method::dopri5, 0x247a24168eb2660dull},
};

TEST(ClothContact, SameBitsOnAnyThreadCountAndAcrossRestore) {
  ThreadPool pool(2);
  for (const test::Golden& golden : kContactGolden) {
    const std::uint64_t serial = contact_scene(golden.method, nullptr, false);
    EXPECT_EQ(serial, contact_scene(golden.method, &pool, false)) << method_name(golden.method) << ": two threads";
    EXPECT_EQ(serial, contact_scene(golden.method, nullptr, true)) << method_name(golden.method) << ": restored";
    EXPECT_EQ(serial, golden.hash) << method_name(golden.method) << ": golden hash 0x" << std::hex << serial;
  }
}

TEST(ClothContact, BadThicknessAndFrictionAreRefusedByName) {
  ClothSpec spec = scenes::hanging_cloth(11);  // spacing 0.1 m: at most 5 cm thick
  for (double bad : {0.0, -1e-3, std::nan(""), HUGE_VAL, 0.051}) {
    spec.thickness = bad;
    const std::string reason = validate(spec);
    EXPECT_NE(reason.find("thickness"), std::string::npos) << bad << ": " << reason;
  }
  spec.thickness = 0.05;
  EXPECT_EQ(validate(spec), "");
  ClothContact contact;
  for (const auto& [mu_s, mu_k] : {std::pair{0.2, 0.3}, {-0.1, 0.0}, {std::nan(""), 0.1}, {101.0, 0.1}}) {
    contact.static_friction = mu_s;
    contact.kinetic_friction = mu_k;
    const std::string reason = validate(contact);
    EXPECT_NE(reason.find("friction"), std::string::npos) << mu_s << ", " << mu_k << ": " << reason;
  }
}

}  // namespace
}  // namespace drape
