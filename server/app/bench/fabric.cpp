// The fabric suite: the textile industry's tests reproduced on Drape's fabrics, and how far the
// shape of a fabric at rest depends on the lattice's resolution.
//
// Cantilever (Peirce 1930, ASTM D1388). A strip 2.5 cm wide (or 8 cells, where that is narrower:
// a strip bends alike across its width, which does not enter the test) lies on a platform and
// is pushed over its edge until the line from the edge to the overhang's tip, bent down by the
// strip's own weight W = rho g (N/m^2), makes 41.5 degrees with the horizontal; the overhang l is
// then twice the bending length c, and the rigidity is B = W c^3. (Peirce's formula
// c = l (cos(theta / 2) / (8 tan theta))^(1/3) gives 0.509 l at 41.5 degrees, 5.6 % high in B; the
// standard's rule is the exact one.) Here the platform is two pinned columns of particles (the
// strip is clamped flat at the edge, as the platform holds the part resting on it), the overhang
// has n cells, and the strip starts flat and settles under a global damping of twice the first
// bending mode's frequency (the static shape does not depend on it) for kSettleTimeConstants of
// that mode's time constants. A strip cut along u bends with B_u; along v, with B_v (the
// fabric's u and v members swapped).
//
// Resolution independence. A 1 m square of the fabric hangs from its two top corners, and (for
// four of the fabrics, in a full run) another is dropped flat onto a sphere (radius 0.3 m) from
// 5 cm above it; each settles for a
// few seconds under the same damping per unit area (the rest shape does not depend on it) at
// n x n, 2n x 2n, ... The distance between two resolutions' shapes is the largest, over the
// coarser lattice's particles, of the distance to the finer lattice's surface at the same
// material point (bilinear in the finer lattice's cell).
//
// Drape coefficient (Cusick; drape_test.hpp) per preset at n = 33, 65 and 129 particles across the
// 30 cm specimen (32, 64 and 128 cells), with the outlines of its shadow; the presets' DCs
// against their bending lengths c = (B / (rho g))^(1/3), B the geometric mean of B_u and B_v.
//
// The seed's characters. The shipped materials scene (canvas, silk, knit and rubber, level and
// held at two corners, swinging down) at 3 s: each cloth's lowest point, and the folds of its
// free edge.

#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "drape/core/material.hpp"
#include "drape/core/simulation.hpp"
#include "drape_test.hpp"
#include "protocol_schema.hpp"
#include "served_world.hpp"
#include "suites.hpp"
#include "thread_pool.hpp"

namespace drape::bench {
namespace {

constexpr double kFrame = 1.0 / 60.0;     // s
constexpr double kPi = 3.14159265358979323846;
constexpr double kStandardAngle = 41.5 * kPi / 180.0;  // rad
constexpr double kAngleTolerance = 0.05 * kPi / 180.0;  // rad
constexpr int kSecantSteps = 4;
constexpr double kSettleTimeConstants = 9.0;  // of the strip's first mode: e^-9 of the start left
constexpr double kStripWidth = 0.025;                  // m
constexpr int kMostStripParticles = 9;                 // across the strip: at most 8 cells
constexpr double kGravity = 9.8;                       // m/s^2, the core's default |g|
constexpr double kRigidityTolerance = 0.10;            // of the specified B (the target)
constexpr double kQuickRigidityTolerance = 0.25;       // at the quick run's 16 and 32 cells
constexpr double kShapeTolerance = 0.01;               // m, between 64^2 and 128^2
constexpr double kSettledShape = 1e-3;                 // m: shapes this close count as converged
constexpr double kCharacterSpread = 0.05;              // m, of the materials scene's lowest points
constexpr double kRestDamping = 4.0;                   // 1/s: global damping per unit mass at rest tests
constexpr double kSettleSeconds = 4.0;                 // s
constexpr double kDrapeTolerance = 0.03;               // of DC, between 64 and 128 cells (the target)
constexpr double kSettledDrape = 0.005;                // of DC, over the last second

// The fabric with its u and v members exchanged: a strip cut along v, built along u.
Fabric turned(Fabric f) {
  std::swap(f.stretch_u, f.stretch_v);
  std::swap(f.bending_u, f.bending_v);
  return f;
}

struct Cantilever {
  double overhang = 0.0;  // m
  double angle = 0.0;     // rad, of the chord from the edge to the tip
  double rigidity = 0.0;  // N*m, recovered
  bool diverged = false;
};

// The chord angle of a strip of fabric f overhanging by l with n cells along it, at rest.
Cantilever bend_strip(const Fabric& f, int n, double overhang, Executor* executor) {
  const double s = overhang / n;
  ClothSpec spec;
  spec.nx = n + 2;  // column 0 and 1 on the platform, 1 at its edge
  spec.ny = std::clamp(static_cast<int>(std::lround(kStripWidth / s)) + 1, 3, kMostStripParticles);
  spec.width = (spec.nx - 1) * s;
  spec.height = (spec.ny - 1) * s;
  spec.origin = {-s, 0.0, -0.5 * spec.height};
  spec.u_axis = {1.0, 0.0, 0.0};
  spec.v_axis = {0.0, 0.0, 1.0};
  spec.fabric = f;
  spec.self_collision = false;
  // The first clamped-free mode, omega = 3.516 sqrt(B / (rho l^4)), damped at twice it.
  const double omega = 3.516 * std::sqrt(f.bending_u / (f.density * std::pow(overhang, 4)));
  Simulation sim;
  sim.set_sleep(SleepSettings{false});
  sim.set_executor(executor, 0);
  const ClothId id = sim.add_cloth(spec);
  spec.forces.damping = 2.0 * omega * sim.model(id).mass;
  sim.set_forces(id, spec.forces);
  std::vector<int> clamp;
  for (int j = 0; j < spec.ny; ++j) clamp.insert(clamp.end(), {j * spec.nx, j * spec.nx + 1});
  sim.pin_at_rest(id, clamp);
  const int frames = static_cast<int>(std::ceil(kSettleTimeConstants / omega / kFrame));
  Cantilever out;
  out.overhang = overhang;
  for (int k = 0; k < frames && !sim.health(id).diverged; ++k) sim.advance(kFrame);
  out.diverged = sim.health(id).diverged;
  const int mid = spec.ny / 2;
  const Vec3 edge = sim.positions(id).row(mid * spec.nx + 1).transpose();
  const Vec3 tip = sim.positions(id).row(mid * spec.nx + spec.nx - 1).transpose();
  out.angle = std::atan2(edge.y() - tip.y(), tip.x() - edge.x());
  return out;
}

// The standard's procedure: the overhang l at which the chord reaches 41.5 degrees gives c = l / 2
// (exact for the inextensible elastica: its chord angle at l = 2 c is 41.49 degrees), and B. The
// first overhang is first_ratio times 2 c for the specified B (1, or the guess from the coarser
// resolution's result: only where the search starts); then secant steps on l^3 (the angle grows about as
// l^3 there) until the angle is within kAngleTolerance of the standard's, at most kSecantSteps.
Cantilever cantilever(const Fabric& f, int n, double first_ratio, Executor* executor) {
  Cantilever a = bend_strip(f, n, first_ratio * 2.0 * std::cbrt(f.bending_u / (f.density * kGravity)), executor);
  std::optional<Cantilever> previous;
  for (int step = 0; step < kSecantSteps && !a.diverged && std::abs(a.angle - kStandardAngle) > kAngleTolerance;
       ++step) {
    const double l3 = std::pow(a.overhang, 3);
    double next = l3 * kStandardAngle / a.angle;  // through the origin, first
    if (previous) {
      const double p3 = std::pow(previous->overhang, 3);
      next = l3 + (kStandardAngle - a.angle) * (l3 - p3) / (a.angle - previous->angle);
    }
    previous = a;
    a = bend_strip(f, n, std::cbrt(next), executor);
  }
  a.rigidity = f.density * kGravity * std::pow(0.5 * a.overhang, 3);
  return a;
}

// A 1 m square of fabric at rest at n x n: hanging from its top corners, or draped on a sphere.
struct Rest {
  Field3 x;
  int n = 0;
  bool diverged = false;
};

Rest settle(const Fabric& f, int n, bool on_sphere, Executor* executor) {
  ClothSpec spec;
  spec.nx = spec.ny = n;
  spec.fabric = f;
  if (on_sphere) {
    spec.origin = {-0.5, 0.35, 0.5};
    spec.u_axis = {1.0, 0.0, 0.0};
    spec.v_axis = {0.0, 0.0, -1.0};
  } else {
    spec.origin = {-0.5, 0.0, 0.0};
    spec.pins = PinPreset::top_corners;
  }
  Simulation sim;
  const ClothId id = add_settling_cloth(sim, spec, kRestDamping, executor);
  if (on_sphere) {
    Obstacle ball;
    ball.shape = ObstacleShape::sphere;
    ball.center = Vec3::Zero();
    ball.radius = 0.3;
    sim.add_obstacle(ball);
  }
  for (double t = 0.0; t < kSettleSeconds && !sim.health(id).diverged; t += kFrame) sim.advance(kFrame);
  return {sim.positions(id), n, sim.health(id).diverged};
}

// Position of the n x n lattice's surface at material point (u, v) in [0, 1]^2, bilinear.
Vec3 at(const Rest& r, double u, double v) {
  const double fu = u * (r.n - 1), fv = v * (r.n - 1);
  const int i = std::min(r.n - 2, static_cast<int>(fu)), j = std::min(r.n - 2, static_cast<int>(fv));
  const double a = fu - i, b = fv - j;
  const auto p = [&](int di, int dj) -> Vec3 { return r.x.row((j + dj) * r.n + i + di).transpose(); };
  return (1 - a) * (1 - b) * p(0, 0) + a * (1 - b) * p(1, 0) + (1 - a) * b * p(0, 1) + a * b * p(1, 1);
}

// The largest distance from a particle of the coarser shape to the finer surface, m.
double shape_distance(const Rest& coarse, const Rest& fine) {
  double most = 0.0;
  for (int j = 0; j < coarse.n; ++j) {
    for (int i = 0; i < coarse.n; ++i) {
      const Vec3 p = coarse.x.row(j * coarse.n + i).transpose();
      most = std::max(most, (p - at(fine, static_cast<double>(i) / (coarse.n - 1), static_cast<double>(j) / (coarse.n - 1))).norm());
    }
  }
  return most;
}

// The shipped materials scene at time t: per cloth, its lowest point and the folds of its free
// edge (row 0): local extrema of the edge's out-of-plane offset z, ignoring wiggles below
// kFoldDepth.
struct Character {
  std::string name;
  double lowest = 0.0;  // m, height of the lowest particle
  double spread = 0.0;  // m, of the free edge's z
  int folds = 0;
};
constexpr double kFoldDepth = 0.005;  // m

int folds_of(const std::vector<double>& z) {
  int folds = 0, direction = 0;
  double pivot = z.front();
  for (double value : z) {
    const int now = value > pivot + kFoldDepth ? 1 : value < pivot - kFoldDepth ? -1 : 0;
    if (now == 0) continue;
    if (direction != 0 && now != direction) ++folds;
    direction = now;
    pivot = value;
  }
  return folds;
}

std::vector<Character> materials_at(double t) {
  ServedWorld world(WorldLimits{});
  const nlohmann::json scene = read_scene("materials");
  if (protocol::check_object(scene, protocol::scene_def()) || world.load_scene(scene)) return {};
  for (double time = 0.0; time < t - 1e-9; time += kFrame) world.advance(kFrame);
  std::vector<Character> out;
  const nlohmann::json state = world.state_json(world.frame());
  for (const nlohmann::json& cloth : state["cloths"]) {
    const Field3& x = world.simulation().positions(cloth["id"].get<int>());
    const int nx = cloth["nx"].get<int>();
    Character c;
    c.name = cloth["name"].get<std::string>();
    c.lowest = x.col(1).minCoeff();
    std::vector<double> edge(x.col(2).data(), x.col(2).data() + nx);
    c.spread = *std::max_element(edge.begin(), edge.end()) - *std::min_element(edge.begin(), edge.end());
    c.folds = folds_of(edge);
    out.push_back(c);
  }
  return out;
}

// The cantilever test of every preset along u and v (quick: along u) at each resolution.
void cantilever_tests(const BenchOptions& o, SuiteResult& result) {
  const std::vector<std::string> presets = fabric_preset_names();
  const std::vector<int> cells = o.quick ? std::vector<int>{16, 32} : std::vector<int>{32, 64, 128};
  Table strips("fabric_cantilever",
               "fabric: cantilever bending test (ASTM D1388), 2.5 cm strips cut along u and v, n cells along the "
               "overhang; the overhang at 41.5 degrees is 2 c, and B recovered = rho g c^3",
               {{"preset"},
                {"strip"},
                {"cells"},
                {"overhang_cm", 4},
                {"angle_deg", 3},
                {"bending_length_cm", 4},
                {"B_specified_uNm", 4},
                {"B_recovered_uNm", 4},
                {"error_percent", 3}});
  Plot rigidity("fabric_cantilever", "fabric: cantilever, recovered over specified bending rigidity",
                "cells along the overhang", "B recovered / B specified");
  rigidity.log_y = false;
  double worst = 0.0;
  std::string worst_case;
  for (const std::string& name : presets) {
    for (const bool along_v : o.quick ? std::vector<bool>{false} : std::vector<bool>{false, true}) {
      const Fabric f = along_v ? turned(*fabric_preset(name)) : *fabric_preset(name);
      Series series(name + (along_v ? " v" : " u"));
      double ratio = 1.0;  // where the search for the overhang starts, over 2 c
      for (int n : cells) {
        progress(o, "fabric: cantilever %s along %s, %d cells", name.c_str(), along_v ? "v" : "u", n);
        const Cantilever c = cantilever(f, n, ratio, nullptr);  // a strip of at most 9 x 130: one thread
        // The error is of first order in the spacing: at twice the cells, about half as far from 1.
        const double found = c.overhang / (2.0 * std::cbrt(f.bending_u / (f.density * kGravity)));
        ratio = 1.0 - 0.5 * (1.0 - found);
        const double error = c.rigidity / f.bending_u - 1.0;
        strips.add({name, std::string(along_v ? "v" : "u"), static_cast<long>(n), 100.0 * c.overhang,
                    c.angle * 180.0 / kPi, 50.0 * c.overhang, 1e6 * f.bending_u, 1e6 * c.rigidity, 100.0 * error});
        series.x.push_back(n);
        series.y.push_back(c.rigidity / f.bending_u);
        const std::string key = name + (along_v ? " v " : " u ") + std::to_string(n);
        result.figures["cantilever_error_percent"][key] = 100.0 * error;
        if (c.diverged || !(std::abs(error) <= worst)) {
          worst = c.diverged ? INFINITY : std::abs(error);
          worst_case = key + (c.diverged ? " (diverged)" : "");
        }
      }
      rigidity.series.push_back(std::move(series));
    }
  }
  // Quick runs take 16 and 32 cells; at 16 the first-order error (README) is about twice the 7 %
  // of 32 cells, hence their looser tolerance.
  result.check(std::string("cantilever: recovered B within ") + (o.quick ? "25" : "10") +
                   " % of the specified, every preset, direction and resolution",
               worst <= (o.quick ? kQuickRigidityTolerance : kRigidityTolerance),
               "worst " + format_number(100.0 * worst, 3) + " % (" + worst_case + ")");
  result.tables.push_back(std::move(strips));
  result.plots.push_back(std::move(rigidity));
}

// How far the rest shapes of each preset (quick: canvas and knit) at successive resolutions lie
// apart, hanging and (full runs, the drape-test fabrics) on a sphere.
void resolution_tests(const BenchOptions& o, Executor* executor, SuiteResult& result) {
  const std::vector<std::string> presets = fabric_preset_names();
  const std::vector<int> sizes = o.quick ? std::vector<int>{16, 32, 64} : std::vector<int>{32, 64, 128};
  const std::vector<std::string> rest_presets = o.quick ? std::vector<std::string>{"canvas", "knit"} : presets;
  Table shapes("fabric_resolution",
               "fabric: a 1 m square at rest (4 s, damped) hanging from its top corners and draped on a 0.3 m "
               "sphere: largest distance between the shapes at two resolutions, at common material points",
               {{"preset"}, {"scene"}, {"coarse"}, {"fine"}, {"distance_mm", 3}});
  bool converging = true, within = true;
  std::string detail, hanging_detail;
  for (const std::string& name : rest_presets) {
    const Fabric f = *fabric_preset(name);
    // The sphere drape (with self-contact) only for the drape-test fabrics of a full run.
    const bool drapes = !o.quick && (name == "canvas" || name == "silk" || name == "cotton" || name == "polyester");
    for (const bool on_sphere : drapes ? std::vector<bool>{false, true} : std::vector<bool>{false}) {
      const char* scene = on_sphere ? "sphere" : "hanging";
      std::vector<Rest> rests;
      for (int n : sizes) {
        progress(o, "fabric: %s %s at %d x %d", name.c_str(), scene, n, n);
        rests.push_back(settle(f, n, on_sphere, executor));
      }
      std::vector<double> distances;
      for (std::size_t k = 0; k + 1 < rests.size(); ++k) {
        const double d = shape_distance(rests[k], rests[k + 1]);
        distances.push_back(d);
        shapes.add({name, std::string(scene), static_cast<long>(sizes[k]), static_cast<long>(sizes[k + 1]), 1e3 * d});
        result.figures["resolution_distance_mm"][name + " " + scene + " " + std::to_string(sizes[k]) + "-" +
                                                 std::to_string(sizes[k + 1])] = 1e3 * d;
      }
      bool diverged = false;
      for (const Rest& r : rests) diverged = diverged || r.diverged;
      const double last = distances.back();
      if (!on_sphere) {
        converging = converging && !diverged && (last <= distances.front() || last <= kSettledShape);
        hanging_detail +=
            name + " " + format_number(1e3 * distances.front(), 3) + " -> " + format_number(1e3 * last, 3) + " mm; ";
      }
      if (!o.quick) within = within && !diverged && last <= kShapeTolerance;
      detail += name + " " + scene + " " + format_number(1e3 * last, 3) + " mm; ";
    }
  }
  result.check(
      "resolution: hanging shapes converge (the finest pair no farther apart than the coarsest, or within "
      "1 mm)",
      converging, hanging_detail);
  if (!o.quick)
    result.check(
        "resolution: 64^2 and 128^2 shapes within 1 cm, every preset (hanging) and canvas, silk, "
        "cotton, polyester (on the sphere)",
        within, detail);
  result.tables.push_back(std::move(shapes));
}

// The seed's characters in the materials scene at 3 s.
void materials_tests(const BenchOptions& o, SuiteResult& result) {
  progress(o, "fabric: the materials scene to 3 s");
  Table characters("fabric_materials",
                   "fabric: the materials scene at t = 3 s: the four characters' lowest points and the folds of "
                   "their free edges",
                   {{"cloth"}, {"lowest_point_m", 3}, {"free_edge_spread_mm", 3}, {"free_edge_folds"}});
  double low = INFINITY, high = -INFINITY;
  for (const Character& c : materials_at(3.0)) {
    characters.add({c.name, c.lowest, 1e3 * c.spread, static_cast<long>(c.folds)});
    low = std::min(low, c.lowest);
    high = std::max(high, c.lowest);
    result.figures["materials_lowest_point_m"][c.name] = c.lowest;
    result.figures["materials_free_edge_folds"][c.name] = c.folds;
  }
  result.check("materials: the four characters' lowest points at 3 s spread over at least 5 cm",
               high - low >= kCharacterSpread, format_number(100.0 * (high - low), 3) + " cm");
  result.tables.push_back(std::move(characters));
}

// The drape test of every preset (quick: canvas and silk) at each resolution: the table, one
// plot of outlines per preset, and the checks.
void drape_tests(const BenchOptions& o, Executor* executor, SuiteResult& result) {
  const std::vector<int> sizes = !o.sizes.empty() ? o.sizes
                                 : o.quick        ? std::vector<int>{33}
                                                  : std::vector<int>{33, 65, 129};
  const std::vector<std::string> presets = o.quick ? std::vector<std::string>{"canvas", "silk"} : fabric_preset_names();
  Table table(
      "fabric_drape",
      "fabric: Cusick drape test, a 30 cm disc on an 18 cm support, n particles across; drape coefficient, "
      "nodes, and the bending length c = (B / rho g)^(1/3)",
      {{"preset"}, {"n"}, {"bending_length_cm", 3}, {"drape_coefficient", 3}, {"nodes"}, {"dc_change_last_s", 2}});
  struct Finest {
    std::string name;
    double bending_length, coefficient;
  };
  std::vector<Finest> finest;
  bool converged = true, sane = true, settled = true;
  std::string change_detail, sane_detail;
  for (const std::string& name : presets) {
    const Fabric f = *fabric_preset(name);
    const double c = std::cbrt(std::sqrt(f.bending_u * f.bending_v) / (f.density * kGravity));
    Plot outline("fabric_drape_" + name, "fabric: drape test, " + name + ": the shadow's outline", "x (cm)", "z (cm)");
    outline.equal_aspect = true;
    for (const auto& [radius, label] : {std::pair{kSpecimenRadius, "specimen"}, std::pair{kSupportRadius, "support"}}) {
      Series circle(label, true, true);
      circle.markers = false;
      for (int k = 0; k <= 120; ++k) {
        circle.x.push_back(100.0 * radius * std::cos(2.0 * kPi * k / 120));
        circle.y.push_back(100.0 * radius * std::sin(2.0 * kPi * k / 120));
      }
      outline.series.push_back(std::move(circle));
    }
    std::vector<double> coefficients;
    for (int n : sizes) {
      progress(o, "fabric: drape test %s at %d x %d", name.c_str(), n, n);
      const Drape d = cusick(f, n, executor);
      table.add({name, static_cast<long>(n), 100.0 * c, d.coefficient, static_cast<long>(d.nodes), d.change});
      result.figures["drape_coefficient"][name + " " + std::to_string(n)] = d.coefficient;
      result.figures["drape_nodes"][name + " " + std::to_string(n)] = d.nodes;
      coefficients.push_back(d.coefficient);
      sane = sane && !d.diverged && d.coefficient > 0.0 && d.coefficient < 1.0;
      settled = settled && d.change <= kSettledDrape;
      Series s(std::to_string(n) + " x " + std::to_string(n));
      s.markers = false;
      // The outline's bins run from angle -pi (atan2's range shifted by pi: bin k at k + 1/2 degrees - 180).
      for (int k = 0; k <= kSilhouetteBins; ++k) {
        const double angle = 2.0 * kPi * ((k % kSilhouetteBins) + 0.5) / kSilhouetteBins - kPi;
        s.x.push_back(100.0 * d.radius[k % kSilhouetteBins] * std::cos(angle));
        s.y.push_back(100.0 * d.radius[k % kSilhouetteBins] * std::sin(angle));
      }
      outline.series.push_back(std::move(s));
    }
    if (o.sizes.empty() && coefficients.size() >= 3) {
      const double change = std::abs(coefficients[2] - coefficients[1]);
      converged = converged && change <= kDrapeTolerance;
      change_detail += name + " " + format_number(change, 2) + "; ";
    }
    sane_detail += name + " " + format_number(coefficients.back(), 3) + "; ";
    finest.push_back({name, c, coefficients.back()});
    result.plots.push_back(std::move(outline));
  }
  result.check("drape: every drape coefficient in (0, 1), no divergence", sane, sane_detail);
  result.check("drape: every reading settled (DC within 0.005 of its value a second before)", settled, "");
  if (!o.quick && o.sizes.empty()) {
    result.check("drape: DC changes by at most 0.03 between 64 and 128 cells, every preset", converged, change_detail);
  }
  // The order: every pair of presets whose bending lengths differ has its DCs in the same order.
  int inversions = 0, pairs = 0;
  std::string inverted;
  for (std::size_t a = 0; a < finest.size(); ++a) {
    for (std::size_t b = a + 1; b < finest.size(); ++b) {
      ++pairs;
      if ((finest[a].bending_length - finest[b].bending_length) * (finest[a].coefficient - finest[b].coefficient) < 0) {
        ++inversions;
        inverted += finest[a].name + "/" + finest[b].name + " ";
      }
    }
  }
  result.figures["drape_order_inversions"] = inversions;
  result.check("drape: the presets' DCs order as their bending lengths do", inversions == 0,
               std::to_string(inversions) + " of " + std::to_string(pairs) + " pairs inverted " + inverted);
  result.tables.push_back(std::move(table));
}

}  // namespace

SuiteResult fabric_suite(const BenchOptions& o) {
  SuiteResult result;
  ThreadPool pool(2);
  const auto runs = [&](const char* test) {
    return o.tests.empty() || std::find(o.tests.begin(), o.tests.end(), test) != o.tests.end();
  };
  if (runs("cantilever")) cantilever_tests(o, result);
  if (runs("resolution")) resolution_tests(o, &pool, result);
  if (runs("drape")) drape_tests(o, &pool, result);
  if (runs("materials")) materials_tests(o, result);
  return result;
}

}  // namespace drape::bench
