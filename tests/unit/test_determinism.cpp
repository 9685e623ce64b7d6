// Determinism: the same scene and the same sequence of changes give bit-identical states across
// runs and across thread counts and row banding, and match a committed golden hash.

#include <gtest/gtest.h>

#include "drape/core/scenes.hpp"
#include "test_support.hpp"
#include "thread_pool.hpp"

namespace drape {
namespace {

// Runs tasks one after another but reports a concurrency of 3, so the core splits rows into
// three bands: a different banding on one thread.
class ThreeBands final : public Executor {
 public:
  int concurrency() const override { return 3; }
  void run(int tasks, void* context, void (*task)(void*, int)) override {
    for (int t = tasks - 1; t >= 0; --t) task(context, t);  // in reverse, to be sure order is irrelevant
  }
};

// A busy scene: aerodynamic wind, a grab dragged around, a sphere and the ground with friction,
// a parameter change in mid-run, two cloths; steps of at most dt, or `substeps` a frame; the
// adaptive methods' error per step `tolerance`.
std::uint64_t run_busy_scene(Method method, Executor* executor, double dt, int substeps = 0, double tolerance = 1e-5) {
  Simulation sim;
  sim.set_sleep(SleepSettings{false});
  // The sheet starts through the flag: contact between the two would hold them interlocked.
  ClothContact apart;
  apart.enabled = false;
  sim.set_cloth_contact(apart);
  ClothSpec flag = scenes::hanging_cloth(16);
  flag.pins = PinPreset::top_edge;
  flag.forces.wind = {WindModel::aerodynamic, {0.0, 0.0, 4.0}, 0.5};
  flag.self_collision = false;
  const ClothId a = sim.add_cloth(flag);
  ClothSpec sheet = scenes::swinging_cloth(14, 500.0, 1e-3, 0.02);
  sheet.pins = PinPreset::none;
  sheet.origin = {-0.5, 0.6, 0.5};
  sheet.self_collision = false;
  const ClothId b = sim.add_cloth(sheet);
  Obstacle ball;
  ball.shape = ObstacleShape::sphere;
  ball.center = {0.0, 0.2, 0.0};
  ball.radius = 0.25;
  sim.add_obstacle(ball);
  Obstacle ground;
  ground.shape = ObstacleShape::plane;
  ground.center = {0.0, -0.6, 0.0};
  sim.add_obstacle(ground);
  Stepping stepping;
  stepping.method = method;
  stepping.dt = dt;
  stepping.substeps = substeps;
  stepping.tolerance = tolerance;
  sim.set_stepping(stepping);
  sim.set_executor(executor, 0);
  for (int frame = 0; frame < 30; ++frame) {
    if (frame == 5) sim.grab(a, 5, Vec3(-0.3, 0.0, 0.3));
    if (frame == 15) {
      ExternalForces forces = sim.spec(a).forces;
      forces.wind.velocity = {2.0, 0.0, -3.0};
      sim.set_forces(a, forces);
    }
    if (frame == 20) sim.release(a, 5);
    sim.advance(1.0 / 60.0);
  }
  EXPECT_FALSE(sim.health(a).diverged || sim.health(b).diverged) << sim.health(a).reason << sim.health(b).reason;
  return test::state_hash(sim);
}

// Golden hashes of the scene above, per method. A change to the numerics that alters any bit of
// the result must update them deliberately.
const test::Golden kGolden[] = {
    {Method::rk4, 0xea815081ff2f4045ull},
    {Method::velocity_verlet, 0x82da87959a85ec8bull},
    {Method::symplectic_euler, 0x72d92ac96640b317ull},
    {Method::dopri5, 0xc70d2a7332d9c2efull},
};

// Each golden method's run gives the same bits run to run, on two threads and in three bands,
// and its golden hash.
template <class Run, std::size_t N>
void expect_golden_everywhere(Run run, const test::Golden (&goldens)[N]) {
  ThreadPool pool(2);
  ThreeBands three;
  for (const test::Golden& golden : goldens) {
    const std::uint64_t serial = run(golden.method, nullptr);
    EXPECT_EQ(serial, run(golden.method, nullptr)) << method_name(golden.method) << ": run to run";
    EXPECT_EQ(serial, run(golden.method, &pool)) << method_name(golden.method) << ": two threads";
    EXPECT_EQ(serial, run(golden.method, &three)) << method_name(golden.method) << ": three bands";
    EXPECT_EQ(serial, golden.hash) << method_name(golden.method) << ": golden hash 0x" << std::hex << serial;
  }
}

std::uint64_t run_scene(Method method, Executor* executor) { return run_busy_scene(method, executor, 2.5e-4); }

TEST(Determinism, GoldenHashIsIndependentOfThreadsAndBands) { expect_golden_everywhere(run_scene, kGolden); }

// The implicit methods on the same scene at four steps per frame (where the explicit ones need
// about 70).
const test::Golden kImplicitGolden[] = {
    {Method::backward_euler, 0x0b9be5b6bed0d316ull},
    {Method::bdf2, 0x83fb1f526775e866ull},
    {Method::implicit_midpoint, 0xf541a689ca7eac35ull},
};

std::uint64_t run_implicit_scene(Method method, Executor* executor) {
  return run_busy_scene(method, executor, 1.0 / 240.0, 4);
}

TEST(Determinism, ImplicitGoldenHashIsIndependentOfThreadsAndBands) {
  expect_golden_everywhere(run_implicit_scene, kImplicitGolden);
}

// And with their error control (auto_dt, steps of at most a frame, the tolerance 1e-4).
const test::Golden kControlledGolden[] = {
    {Method::backward_euler, 0xc7955e054d4fcb31ull},
    {Method::bdf2, 0xc63acaa229078f9dull},
    {Method::implicit_midpoint, 0xad450af67dbce565ull},
};

std::uint64_t run_controlled_scene(Method method, Executor* executor) {
  return run_busy_scene(method, executor, 1.0 / 60.0, 0, 1e-4);
}

TEST(Determinism, ErrorControlledGoldenHashIsIndependentOfThreadsAndBands) {
  expect_golden_everywhere(run_controlled_scene, kControlledGolden);
}

// Drops the cloth onto a sphere of radius 0.2 m at the origin for 30 frames with the method on
// the executor; the hash of the end state.
std::uint64_t drop_on_sphere(const ClothSpec& spec, Method method, Executor* executor) {
  Simulation sim;
  sim.set_sleep(SleepSettings{false});
  const ClothId id = sim.add_cloth(spec);
  Obstacle ball;
  ball.shape = ObstacleShape::sphere;
  ball.center = {0.0, 0.0, 0.0};
  ball.radius = 0.2;
  sim.add_obstacle(ball);
  Stepping stepping;
  stepping.method = method;
  stepping.tolerance = 1e-5;
  sim.set_stepping(stepping);
  sim.set_executor(executor, 0);
  for (int frame = 0; frame < 30; ++frame) sim.advance(1.0 / 60.0);
  EXPECT_FALSE(sim.health(id).diverged) << sim.health(id).reason;
  return test::state_hash(sim);
}

// A horizontal n x n cloth facing +y, its lattice 1 m across, at height y.
ClothSpec level(int n, double y) {
  ClothSpec spec = scenes::hanging_cloth(n);
  spec.u_axis = {1.0, 0.0, 0.0};
  spec.v_axis = {0.0, 0.0, -1.0};
  spec.origin = {-0.5, y, 0.5};
  return spec;
}

// A fabric (bending triples, no flex springs, buckling structural springs) draped over a sphere
// from two corners: the bending rows are banded like the springs'.
std::uint64_t run_fabric(Method method, Executor* executor) {
  ClothSpec spec = level(18, 0.3);
  spec.pins = PinPreset::top_corners;
  spec.fabric = fabric_preset("knit");
  spec.fabric->bending_damping = 1e-6;  // every damped term, bending's too
  return drop_on_sphere(spec, method, executor);
}

const test::Golden kFabricGolden[] = {
    {Method::rk4, 0x6f3ba90ab9784578ull},
    {Method::velocity_verlet, 0xf07c9b8a83835dceull},
    {Method::symplectic_euler, 0xfb0ef0ae5400fca0ull},
    {Method::dopri5, 0xd9b5ed5a2d3a8017ull},
};

TEST(Determinism, FabricGoldenHashIsIndependentOfThreadsAndBands) { expect_golden_everywhere(run_fabric, kFabricGolden); }

// Silk cut to a disc (its weighted kernel, and contact among its kept cells only), as a fabric
// (lumped) or in the seed's per-spring model (tiles), in a gust.
ClothSpec silk_disc_in_a_gust(bool fabric) {
  ClothSpec spec = level(19, 0.25);
  if (fabric) {
    spec.fabric = fabric_preset("silk");
  } else {
    spec.material = *material_preset("silk");
  }
  spec.forces.wind = {WindModel::aerodynamic, {1.0, 0.0, 0.5}, 0.5};
  ClothShape disc;
  disc.kind = ShapeKind::disc;
  disc.radius = 0.45;
  spec.shape = disc;
  return spec;
}

// The fabric disc dropped onto a sphere.
std::uint64_t run_cut(Method method, Executor* executor) {
  return drop_on_sphere(silk_disc_in_a_gust(true), method, executor);
}

const test::Golden kCutGolden[] = {
    {Method::rk4, 0xf1b02b06f15d3185ull},
    {Method::velocity_verlet, 0x176ede603c289fa1ull},
    {Method::symplectic_euler, 0x6bd6582eb6087d51ull},
    {Method::dopri5, 0x61bc79b9fbc0c67full},
};

TEST(Determinism, CutClothGoldenHashIsIndependentOfThreadsAndBands) { expect_golden_everywhere(run_cut, kCutGolden); }

// The per-spring disc: its tiles keep the bits they had before fabrics had lumped masses (the
// goldens below were computed by the build before them, and agree with this one's).
std::uint64_t run_cut_per_spring(Method method, Executor* executor) {
  return drop_on_sphere(silk_disc_in_a_gust(false), method, executor);
}

const test::Golden kCutPerSpringGolden[] = {
    {Method::rk4, 0x674f739f70e88d3full},
    {Method::velocity_verlet, 0x061e6a4f3df4b842ull},
    {Method::symplectic_euler, 0x1ef1c5ac9b1647b3ull},
    {Method::dopri5, 0xfc4ac7daa5e54544ull},
};

TEST(Determinism, CutPerSpringClothGoldenHashIsIndependentOfThreadsAndBands) {
  expect_golden_everywhere(run_cut_per_spring, kCutPerSpringGolden);
}

TEST(Determinism, ChangingThreadsOrRestoringMidRunChangesNothing) {
  for (Method method : {Method::rk4, Method::velocity_verlet, Method::dopri5}) {
    ThreadPool pool(2);
    const auto run = [&](bool switch_threads, bool round_trip) {
      Simulation sim;
      sim.set_sleep(SleepSettings{false});
      ClothSpec spec = scenes::hanging_cloth(16);
      spec.material = *material_preset("knit");
      spec.forces.wind = {WindModel::aerodynamic, {0.0, 0.0, 3.0}, 0.5};
      sim.add_cloth(spec);
      Stepping stepping;
      stepping.method = method;
      stepping.tolerance = 1e-5;
      sim.set_stepping(stepping);
      for (int frame = 0; frame < 20; ++frame) {
        if (switch_threads && frame == 7) sim.set_executor(&pool, 0);
        if (switch_threads && frame == 13) sim.set_executor(nullptr);
        if (round_trip && frame == 10) sim.restore(*sim.snapshot());
        sim.advance(1.0 / 60.0);
      }
      return test::state_hash(sim);
    };
    const std::uint64_t plain = run(false, false);
    EXPECT_EQ(run(true, false), plain) << method_name(method) << ": threads switched mid-run";
    EXPECT_EQ(run(false, true), plain) << method_name(method) << ": snapshot restored mid-run";
  }
}

}  // namespace
}  // namespace drape
