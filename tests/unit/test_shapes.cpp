// Cloths cut to an outline (ClothSpec::shape): which particles a shape keeps, that the rest never
// move and exert nothing, that the kept part moves exactly as a whole cloth of that part would,
// and that a cut cloth drapes over a sphere without passing into it or through itself.
#include <gtest/gtest.h>

#include <cmath>

#include "drape/core/simulation.hpp"
#include "intersections.hpp"
#include "measure.hpp"
#include "shape.hpp"
#include "test_support.hpp"
#include "thread_pool.hpp"

namespace drape {
namespace {

ClothShape disc(double radius) {
  ClothShape s;
  s.kind = ShapeKind::disc;
  s.radius = radius;
  return s;
}

ClothShape polygon(std::vector<Eigen::Vector2d> points) {
  ClothShape s;
  s.kind = ShapeKind::polygon;
  s.points = std::move(points);
  return s;
}

// A horizontal n x n lattice of 1 m, facing +y at height y, centred on the y axis, of a fabric.
ClothSpec horizontal(int n, double y, const char* fabric) {
  ClothSpec spec;
  spec.nx = spec.ny = n;
  spec.origin = Vec3(-0.5, y, 0.5);
  spec.u_axis = Vec3::UnitX();
  spec.v_axis = -Vec3::UnitZ();  // u x v = +y
  spec.fabric = fabric_preset(fabric);
  return spec;
}

TEST(Shapes, ADiscKeepsTheCellsInsideItAndTheParticlesOfThoseCells) {
  const int n = 33;
  const double s = 1.0 / (n - 1), radius = 0.3;
  ClothSpec spec = horizontal(n, 0.0, "cotton");
  spec.shape = disc(radius);
  ASSERT_EQ(validate(spec), "");
  const ClothModel m = make_cloth_model(spec);
  ASSERT_TRUE(m.cut);
  const auto inside = [&](int i, int j) { return std::hypot(i * s - 0.5, j * s - 0.5) <= radius + 1e-9; };
  int cells = 0;
  for (int j = 0; j + 1 < n; ++j) {
    for (int i = 0; i + 1 < n; ++i) {
      const bool corners = inside(i, j) && inside(i + 1, j) && inside(i, j + 1) && inside(i + 1, j + 1);
      EXPECT_EQ(m.kept_cell(i, j), corners) << i << ", " << j;
      cells += corners ? 1 : 0;
    }
  }
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      bool held = false;
      for (int dj = -1; dj <= 0; ++dj)
        for (int di = -1; di <= 0; ++di)
          held =
              held || (i + di >= 0 && j + dj >= 0 && i + di + 1 < n && j + dj + 1 < n && m.kept_cell(i + di, j + dj));
      EXPECT_EQ(m.present(m.index(i, j)), held) << i << ", " << j;
    }
  }
  // The kept cells cover the disc but for a rim of about a cell: |A - pi R^2| within the
  // perimeter times a cell's diagonal.
  EXPECT_NEAR(cells * s * s, kPi * radius * radius, 2 * kPi * radius * std::sqrt(2.0) * s);
  // The fabric is the kept cells: each gives a quarter of its mass to each corner, and a
  // structural spring weighs half per kept cell beside it.
  EXPECT_NEAR(detail::total_mass(m), spec.fabric->density * cells * s * s, 1e-12);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const auto kept = [&](int ci, int cj) {
        return ci >= 0 && cj >= 0 && ci + 1 < n && cj + 1 < n && m.kept_cell(ci, cj);
      };
      const int around = kept(i, j) + kept(i - 1, j) + kept(i, j - 1) + kept(i - 1, j - 1);
      ASSERT_EQ(m.particle_mass(m.index(i, j)), 0.25 * around * m.mass) << i << ", " << j;
      if (i + 1 < n) {
        ASSERT_EQ(m.spring_weight(0, m.index(i, j)), 0.5 * (kept(i, j) + kept(i, j - 1))) << i << ", " << j;
      }
    }
  }
  EXPECT_EQ(m.present_count(), static_cast<int>(m.cut->vertices.size()));
  EXPECT_TRUE(std::is_sorted(m.cut->vertices.begin(), m.cut->vertices.end()));
  // Every spring the cut keeps joins two present particles; a shear spring is kept exactly
  // where its cell is.
  for (int f = 0; f < kSpringFamilies; ++f) {
    const SpringFamily& fam = m.springs[f];
    for (int j = 0; j + fam.dj < n; ++j) {
      for (int i = std::max(0, -fam.di); i < n - std::max(0, fam.di); ++i) {
        if (m.spring_weight(f, m.index(i, j)) == 0.0) continue;
        EXPECT_TRUE(m.present(m.index(i, j)) && m.present(m.index(i + fam.di, j + fam.dj)))
            << f << ": " << i << ", " << j;
      }
    }
  }
}

// A concave star of ten corners, filled row by row, against the plain test of every lattice
// point: inside by the crossing number, or within a nanometre of an edge.
TEST(Shapes, APolygonKeepsTheCellsWhoseCornersLieInsideIt) {
  const int n = 41;
  const double s = 1.0 / (n - 1);
  std::vector<Eigen::Vector2d> star;
  for (int k = 0; k < 10; ++k) {
    const double angle = 2.0 * kPi * k / 10.0, r = k % 2 == 0 ? 0.45 : 0.2;
    star.emplace_back(0.5 + r * std::cos(angle), 0.5 + r * std::sin(angle));
  }
  // Its first corner, (0.95, 0.5), is the lattice point (38, 20): on the outline, on a row.
  const auto inside = [&](const Eigen::Vector2d& q) {
    bool in = false;
    for (std::size_t k = 0, l = star.size() - 1; k < star.size(); l = k++) {
      const Eigen::Vector2d a = star[k], b = star[l];
      const Eigen::Vector2d ab = b - a;
      const double t = std::clamp((q - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
      if ((a + t * ab - q).norm() <= 1e-9) return true;
      if ((a.y() > q.y()) != (b.y() > q.y()) && q.x() < a.x() + (q.y() - a.y()) * ab.x() / ab.y()) in = !in;
    }
    return in;
  };
  const std::vector<char> cells = detail::kept_cells(polygon(star), n, n, s, s);
  int kept = 0;
  for (int j = 0; j + 1 < n; ++j) {
    for (int i = 0; i + 1 < n; ++i) {
      const bool corners = inside({i * s, j * s}) && inside({(i + 1) * s, j * s}) && inside({i * s, (j + 1) * s}) &&
                           inside({(i + 1) * s, (j + 1) * s});
      ASSERT_EQ(cells[j * n + i] != 0, corners) << i << ", " << j;
      kept += corners ? 1 : 0;
    }
  }
  EXPECT_GT(kept, 100);
  // The corner's own particle (38, 20) is on the outline, and the fill keeps it: the brute force
  // above agrees cell by cell, corners on rows included.
}

TEST(Shapes, PresetsAndEdgesOfACutClothHoldItsOwnParticles) {
  const int n = 21;
  ClothSpec spec = horizontal(n, 0.0, "cotton");
  spec.shape = disc(0.45);
  const ClothModel m = make_cloth_model(spec);
  // The highest row with particles, its two ends symmetric about the middle column.
  const std::vector<int> corners = pin_preset_particles(PinPreset::top_corners, m);
  ASSERT_EQ(corners.size(), 2u);
  const int top = corners[0] / n;
  EXPECT_EQ(corners[1] / n, top);
  EXPECT_EQ(corners[0] % n + corners[1] % n, n - 1);
  for (int i = 0; i < n; ++i) {
    for (int j = top + 1; j < n; ++j) EXPECT_FALSE(m.present(m.index(i, j)));
  }
  const std::vector<int> row = pin_preset_particles(PinPreset::top_edge, m);
  EXPECT_EQ(row.front(), corners[0]);
  EXPECT_EQ(row.back(), corners[1]);
  EXPECT_EQ(static_cast<int>(row.size()), corners[1] - corners[0] + 1);
  EXPECT_EQ(pin_preset_particles(PinPreset::nail, m), std::vector<int>{top * n + (n - 1) / 2});
  // The left edge: the first present particle of every row that has one.
  for (int p : edge_particles(LatticeEdge::left, m)) {
    EXPECT_TRUE(m.present(p));
    for (int i = 0; i < p % n; ++i) EXPECT_FALSE(m.present(m.index(i, p / n)));
  }
  // Pinned on a preset, the simulation holds exactly those particles.
  spec.pins = PinPreset::top_corners;
  Simulation sim;
  const ClothId id = sim.add_cloth(spec);
  ASSERT_EQ(sim.pins(id).size(), 2u);
  EXPECT_EQ(sim.pins(id)[0].particle, corners[0]);
  EXPECT_EQ(sim.pins(id)[1].particle, corners[1]);
}

// A polygon that keeps the particles i in [4, 12], j in [2, 14] of a 17 x 17 lattice of 1/16 m
// cells, and the whole 9 x 13 cloth of that block: hanging from their top corners in wind, the
// kept particles move as the whole cloth's, bit for bit (the cut's weights make the missing
// springs, triples and triangles exact zeros, which every sum adds as the whole cloth's
// boundary does, and weigh the kept part's boundary as the whole cloth's), and the others never
// move; with every method, for a fabric (lumped) and for the seed's per-spring model (tiles).
void expect_kept_part_moves_as_a_whole_cloth(Method method, bool fabric) {
  SCOPED_TRACE(fabric ? "fabric" : "per-spring");
  const double s = 1.0 / 16.0;
  ClothSpec cut;
  cut.nx = cut.ny = 17;
  if (fabric) cut.fabric = fabric_preset("silk");
  cut.shape = polygon({{4 * s, 2 * s}, {12 * s, 2 * s}, {12 * s, 14 * s}, {4 * s, 14 * s}});
  cut.pins = PinPreset::top_corners;
  cut.forces.wind = {WindModel::aerodynamic, Vec3(0.0, 0.0, 4.0), 1.0};
  ASSERT_EQ(validate(cut), "");
  ClothSpec whole = cut;
  whole.shape.reset();
  whole.nx = 9;
  whole.ny = 13;
  whole.width = 8 * s;
  whole.height = 12 * s;
  whole.origin = cut.origin + Vec3(4 * s, 2 * s, 0.0);
  ASSERT_EQ(validate(whole), "");

  const auto run = [method](const ClothSpec& spec, Executor* executor) {
    auto sim = std::make_unique<Simulation>();
    sim->set_sleep(SleepSettings{false});
    Stepping stepping;
    stepping.method = method;
    sim->set_stepping(stepping);
    if (executor) sim->set_executor(executor, 1);
    sim->add_cloth(spec);
    // Explicit Euler needs about 100 times RK4's steps here: a few frames show the same.
    test::run_frames(*sim, method == Method::explicit_euler ? 2 : 30, 1.0 / 60.0);
    return sim;
  };
  const auto a = run(cut, nullptr);
  const auto b = run(whole, nullptr);
  EXPECT_EQ(a->substeps_for(0, 1.0 / 60.0), b->substeps_for(0, 1.0 / 60.0));
  const Field3 rest = initial_positions(cut);
  const ClothModel& m = a->model(0);
  double moved = 0.0;
  for (int j = 0; j < 17; ++j) {
    for (int i = 0; i < 17; ++i) {
      const int p = m.index(i, j);
      if (!m.present(p)) {
        EXPECT_TRUE((a->positions(0).row(p) == rest.row(p)).all()) << "absent particle " << p << " moved";
        EXPECT_TRUE((a->velocities(0).row(p) == 0.0).all());
        continue;
      }
      const int q = (j - 2) * 9 + (i - 4);
      ASSERT_TRUE((a->positions(0).row(p) == b->positions(0).row(q)).all()) << i << ", " << j;
      ASSERT_TRUE((a->velocities(0).row(p) == b->velocities(0).row(q)).all()) << i << ", " << j;
      moved = std::max(moved, (a->positions(0).row(p) - rest.row(p)).matrix().norm());
    }
  }
  EXPECT_GT(moved, method == Method::explicit_euler ? 1e-3 : 0.05);  // it swung in the wind
  // The measurements see only the kept part.
  EXPECT_EQ(a->max_strain(0), b->max_strain(0));
  EXPECT_TRUE(a->cloth_bounds(0).lo == b->cloth_bounds(0).lo && a->cloth_bounds(0).hi == b->cloth_bounds(0).hi);
  const Energy ea = a->energy(0), eb = b->energy(0);
  EXPECT_NEAR(ea.kinetic, eb.kinetic, 1e-12 * std::abs(eb.kinetic));
  EXPECT_NEAR(ea.elastic, eb.elastic, 1e-12 * std::abs(eb.elastic));
  EXPECT_NEAR(ea.gravity, eb.gravity, 1e-12 * std::abs(eb.gravity));
  // Two threads give the same bits.
  ThreadPool pool(2);
  const auto threaded = run(cut, &pool);
  EXPECT_EQ(test::state_hash(*threaded), test::state_hash(*a));
}

class CutClothMethods : public ::testing::TestWithParam<Method> {};

TEST_P(CutClothMethods, TheKeptPartMovesExactlyAsAWholeClothOfThatPart) {
  for (bool fabric : {true, false}) expect_kept_part_moves_as_a_whole_cloth(GetParam(), fabric);
}

INSTANTIATE_TEST_SUITE_P(Shapes, CutClothMethods, ::testing::ValuesIn(all_methods()),
                         [](const ::testing::TestParamInfo<Method>& method) {
                           return std::string(method_name(method.param));
                         });

// A cloth turned from the seed's per-spring model into a fabric, or back, takes the masses and
// weights of its new kind (lumped or tiles), whole or cut, and then moves bit for bit as a cloth
// built that way.
TEST(Shapes, SwitchingBetweenFabricAndPerSpringRebuildsMassesAndWeights) {
  for (bool cut : {false, true}) {
    SCOPED_TRACE(cut ? "disc" : "whole");
    ClothSpec fabric = horizontal(13, 0.3, "cotton");
    fabric.pins = PinPreset::top_corners;
    if (cut) fabric.shape = disc(0.45);
    ClothSpec springs = fabric;
    springs.fabric.reset();
    springs.material = *material_preset("canvas");
    const auto built = [](const ClothSpec& spec) {
      auto sim = std::make_unique<Simulation>();
      sim->add_cloth(spec);
      return sim;
    };
    const auto after_frames = [](Simulation& sim) {
      test::run_frames(sim, 20, 1.0 / 60.0);
      return test::state_hash(sim);
    };
    auto to_fabric = built(springs);
    to_fabric->set_mechanics(0, fabric);
    const ClothModel& lumped = to_fabric->model(0);
    ASSERT_TRUE(lumped.lumped && lumped.weights);
    EXPECT_EQ(lumped.particle_mass(lumped.index(6, 6)), lumped.mass);
    EXPECT_LT(detail::total_mass(lumped), lumped.mass * lumped.present_count());
    auto to_springs = built(fabric);
    to_springs->set_material(0, springs.material);
    const ClothModel& tiles = to_springs->model(0);
    EXPECT_FALSE(tiles.lumped);
    EXPECT_EQ(tiles.weights != nullptr, cut);
    EXPECT_EQ(detail::total_mass(tiles), tiles.mass * tiles.present_count());
    EXPECT_EQ(after_frames(*to_fabric), after_frames(*built(fabric)));
    EXPECT_EQ(after_frames(*to_springs), after_frames(*built(springs)));
  }
}

// A round cloth dropped flat onto a sphere drapes over it: no particle ever inside the sphere,
// no two of its triangles intersecting, the particles outside the disc never moving.
TEST(Shapes, ADiscDroppedOntoASphereDrapesWithoutPenetration) {
  const int n = 33;
  const double radius = 0.15;
  ClothSpec spec = horizontal(n, 0.2, "cotton");
  spec.shape = disc(0.45);
  Simulation sim;
  sim.set_sleep(SleepSettings{false});
  const ClothId id = sim.add_cloth(spec);
  Obstacle ball;
  ball.shape = ObstacleShape::sphere;
  ball.center = Vec3::Zero();
  ball.radius = radius;
  sim.add_obstacle(ball);
  const Field3 rest = sim.positions(id);
  const ClothModel& m = sim.model(id);
  double closest = 1e300;
  for (int frame = 0; frame < 90; ++frame) {
    sim.advance(1.0 / 60.0);
    ASSERT_FALSE(sim.health(id).diverged) << sim.health(id).reason;
    const Field3& x = sim.positions(id);
    for (int p = 0; p < m.particle_count(); ++p) {
      if (m.present(p)) {
        closest = std::min(closest, x.row(p).matrix().norm());
      } else {
        ASSERT_TRUE((x.row(p) == rest.row(p)).all()) << "absent particle " << p << " moved";
      }
    }
  }
  EXPECT_GE(closest, radius * (1.0 - 1e-9));
  const IntersectionReport report = check_intersections(surfaces_of(sim));
  EXPECT_EQ(report.intersecting_pairs, 0);
  // It drapes: its rim hangs below the sphere's equator, its middle rests on the top.
  EXPECT_LT(sim.cloth_bounds(id).lo.y(), -0.05);
  EXPECT_NEAR(sim.positions(id).row(m.index(n / 2, n / 2)).y(), radius, 0.02);
}

TEST(Shapes, BadOutlinesAreRefusedByField) {
  ClothSpec spec = horizontal(17, 0.0, "cotton");
  const auto reason = [&](const ClothShape& shape) {
    ClothSpec s = spec;
    s.shape = shape;
    return validate(s);
  };
  EXPECT_EQ(reason(disc(0.5)), "");  // touching the lattice's edges fits
  EXPECT_NE(reason(disc(0.51)).find("shape.radius: a disc of radius 0.51 m at (0.5, 0.5) m does not fit"),
            std::string::npos)
      << reason(disc(0.51));
  EXPECT_NE(reason(disc(0.0)).find("shape.radius must be"), std::string::npos);
  ClothShape off = disc(0.2);
  off.center = Eigen::Vector2d(0.9, 0.5);
  EXPECT_NE(reason(off).find("does not fit"), std::string::npos);
  ClothShape ellipse;
  ellipse.kind = ShapeKind::ellipse;
  ellipse.radii = Eigen::Vector2d(0.5, 0.6);
  EXPECT_NE(reason(ellipse).find("shape.radii: an ellipse"), std::string::npos);
  ellipse.radii = Eigen::Vector2d(0.5, -0.1);
  EXPECT_NE(reason(ellipse).find("shape.radii must be"), std::string::npos);
  // A bow tie crosses itself.
  EXPECT_NE(reason(polygon({{0.1, 0.1}, {0.9, 0.9}, {0.9, 0.1}, {0.1, 0.9}})).find("crosses itself"),
            std::string::npos);
  // An edge that folds back along the one before it.
  EXPECT_NE(reason(polygon({{0.1, 0.1}, {0.9, 0.1}, {0.5, 0.1}, {0.5, 0.8}})).find("crosses itself"),
            std::string::npos);
  EXPECT_NE(reason(polygon({{0.1, 0.1}, {0.9, 0.1}})).find("shape.points must hold 3"), std::string::npos);
  EXPECT_NE(reason(polygon({{0.1, 0.1}, {1.2, 0.1}, {0.5, 0.8}})).find("shape.points[1] must lie within"),
            std::string::npos);
  // A sliver thinner than a cell keeps no whole cell (and so fewer than 3 particles).
  EXPECT_NE(reason(polygon({{0.1, 0.1}, {0.9, 0.12}, {0.1, 0.14}})).find("holds no whole cell"), std::string::npos);
  // Two pieces.
  EXPECT_NE(reason(polygon(test::necked_outline())).find("more than one piece"), std::string::npos);
  // A concave outline of one piece is a cloth.
  EXPECT_EQ(
      reason(polygon({{0.1, 0.1}, {0.9, 0.1}, {0.9, 0.4}, {0.6, 0.4}, {0.6, 0.6}, {0.9, 0.6}, {0.9, 0.9}, {0.1, 0.9}})),
      "");
  const double c = 1.0 / 16.0;  // the 17 x 17 lattice's cell: the bow of cells (4, 4) and (5, 5)
  EXPECT_NE(reason(polygon({{4 * c, 4 * c},
                            {5 * c, 4 * c},
                            {5 * c, 5 * c},
                            {6 * c, 5 * c},
                            {6 * c, 6 * c},
                            {5 * c, 6 * c},
                            {5 * c, 5 * c},
                            {4 * c, 5 * c}}))
                .find("crosses itself"),
            std::string::npos);  // touching itself at the shared corner is crossing
  const ClothShape joint = polygon({{4 * c, 4 * c}, {5 * c, 4 * c}, {5.5 * c, 4.5 * c}, {6 * c, 5 * c}, {6 * c, 6 * c},
                                    {5 * c, 6 * c}, {4.5 * c, 5.5 * c}, {4 * c, 5 * c}});
  EXPECT_NE(reason(joint).find("meet only at a corner, at particle (5, 5)"), std::string::npos) << reason(joint);
  // Members of another kind of outline.
  ClothShape mixed = disc(0.2);
  mixed.points = {{0.1, 0.1}, {0.2, 0.1}, {0.1, 0.2}};
  EXPECT_EQ(reason(mixed), "shape.points: only a polygon has points");
  ClothSpec chain = spec;
  chain.fabric.reset();
  chain.ny = 1;
  chain.shape = disc(0.1);
  EXPECT_NE(validate(chain).find("at least 2 x 2"), std::string::npos);
}

}  // namespace
}  // namespace drape
