// The precision suite: run time against error (a work-precision diagram).
//
// Each reference scene is integrated over a horizon on which its motion is smooth, by every
// method at a sweep of fixed steps h (and of tolerances for dopri5, and for BDF2 under its error
// control as bdf2_auto); the implicit methods from one step per frame (the quick run sweeps them
// on the swing and the stiff scene only). The reference solution is
// RK4 at a much smaller step h_ref; Richardson extrapolation bounds its own error by
// |x(h_ref) - x(2 h_ref)| / (2^p - 1) (p = 4 where the motion is smooth, p = 1 with contact), and
// only errors at least 100 times that bound are plotted or fitted. The observed order of a
// fixed-step method is the least-squares slope of log(max error) against log(h) over its four
// smallest resolved steps, where the error is asymptotic.

#include <chrono>
#include <cmath>
#include <functional>

#include "drape/core/scenes.hpp"
#include "drape/core/simulation.hpp"
#include "suites.hpp"

namespace drape::bench {
namespace {

struct ReferenceScene {
  std::string name;
  std::string description;
  double horizon = 0.2;  // s
  int frames = 20;       // advance() calls over the horizon: strain is sampled once per frame
  bool smooth = true;    // no contact: RK4 keeps its order
  std::function<ClothId(Simulation&)> build;
  bool implicit_in_quick = false;  // the quick run sweeps the implicit methods here too
};

// The stiff reference cloth: 1 m square at 0.13 kg/m^2 (a polyester tablecloth), every spring
// type of stiffness k and damping ratio 0.01, released level from two corners to swing for 1 s.
// k_text names k in the scene's name, "2e3" for k = 2e3 N/m.
ReferenceScene stiff_scene(int n, double k, const std::string& k_text, bool implicit_in_quick) {
  return {"stiff_" + k_text + "_" + std::to_string(n),
          std::to_string(n) + " x " + std::to_string(n) + " cloth of 1 m, 0.13 kg/m^2, k = " + k_text +
              " N/m, damping ratio 0.01, swinging from two pins for 1 s",
          1.0,
          60,
          true,
          [n, k](Simulation& sim) { return sim.add_cloth(scenes::swinging_cloth(n, k, 0.13 / (double(n) * n), 0.01)); },
          implicit_in_quick};
}

std::vector<ReferenceScene> reference_scenes(bool quick) {
  std::vector<ReferenceScene> scenes;
  scenes.push_back({"swing", "32 x 32 cloth, k = 1e3 N/m, m = 1e-3 kg, damping ratio 0.01, swinging from two pins", 0.2,
                    20, true,
                    [](Simulation& sim) {
                      const ClothId id = sim.add_cloth(scenes::swinging_cloth(32, 1e3, 1e-3, 0.01));
                      scenes::perturb(sim, id, 1e-3);
                      return id;
                    },
                    true});
  scenes.push_back({"gust", "24 x 24 canvas cloth hanging from its top corners, damped, hit by a 4 m/s gust", 0.2, 20,
                    true, [](Simulation& sim) {
                      ClothSpec spec = scenes::hanging_cloth(24);
                      spec.forces.damping = 2e-3;
                      spec.forces.wind = Wind{WindModel::viscous, Vec3(0.0, 0.0, 4.0), 2e-3};
                      return sim.add_cloth(spec);
                    }});
  scenes.push_back({"drape", "24 x 24 silk-like cloth falling onto a sphere (contact from t = 0.05 s)", 0.2, 20, false,
                    [](Simulation& sim) {
                      ClothSpec spec = scenes::swinging_cloth(24, 1e3, 1e-3, 0.02);
                      spec.pins = PinPreset::none;
                      spec.origin = Vec3(-0.5, 0.32, 0.5);
                      const ClothId id = sim.add_cloth(spec);
                      Obstacle sphere;
                      sphere.radius = 0.3;
                      sim.add_obstacle(sphere);
                      return id;
                    }});
  // Stiff cloth, where the explicit methods' stable step falls as sqrt(m / k) and the implicit
  // ones have none (the quick run: the softer at 16 x 16 only).
  if (quick) {
    scenes.push_back(stiff_scene(16, 2e3, "2e3", true));
  } else {
    scenes.push_back(stiff_scene(32, 2e3, "2e3", true));
    scenes.push_back(stiff_scene(32, 1e5, "1e5", true));
  }
  return scenes;
}

struct Run {
  Field3 x;  // final positions (n x 3), m
  Energy energy;
  double max_strain = 0.0;  // largest over the frames
  double wall = 0.0;        // s
  std::uint64_t steps = 0, evaluations = 0;
  bool diverged = false;
};

Run integrate(const ReferenceScene& scene, const Stepping& stepping) {
  Simulation sim;
  sim.set_sleep(SleepSettings{false});
  const ClothId id = scene.build(sim);
  // The suite measures the integrators: contact of the cloth with itself, which has its own
  // suite (drape bench contact), stays out of the reference scenes.
  sim.set_surface(id, std::nullopt, false);
  sim.set_stepping(stepping);
  Run run;
  const double frame = scene.horizon / scene.frames;
  const auto start = std::chrono::steady_clock::now();
  for (int f = 0; f < scene.frames && !run.diverged; ++f) {
    run.diverged = !sim.advance(frame).diverged.empty();
    run.max_strain = std::max(run.max_strain, sim.max_strain(id));
  }
  run.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  run.x = sim.positions(id);
  run.energy = sim.energy(id);
  run.steps = sim.counters().steps;
  run.evaluations = sim.counters().force_evaluations;
  return run;
}

// Per-particle distance |x_i - y_i| (m): its max and root mean square.
std::pair<double, double> distance_stats(const Field3& x, const Field3& y) {
  const Eigen::ArrayXd d = (x - y).matrix().rowwise().norm().array();
  return {d.maxCoeff(), std::sqrt(d.square().mean())};
}

// Least-squares slope of log y against log x.
double log_slope(const std::vector<double>& x, const std::vector<double>& y) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double lx = std::log(x[k]), ly = std::log(y[k]);
    sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

// A series of the diagram: a method and how its steps are solved. Every method has one with
// its defaults; `linearized` is the step production cloth solvers take (Baraff and Witkin 1998,
// Blender): backward Euler's first Newton iteration taken as it is, its linear system solved by
// conjugate gradients stopped at a relative residual of 1e-2. A series sweeps either fixed
// steps or, under an error control (dopri5's, or an implicit method's with auto_dt, steps of at
// most a frame), tolerances.
struct Variant {
  std::string name;
  Method method;
  std::vector<int> steps_per_frame;  // the fixed-step sweep
  bool linearized = false;
  std::vector<double> tolerances = {};  // the error-controlled sweep (m), if not empty
  bool adaptive() const { return !tolerances.empty(); }
};

Stepping variant_stepping(const Variant& variant, double setting, double frame) {
  Stepping s = fixed_step(variant.method, setting);
  if (variant.adaptive()) s.auto_dt = true, s.dt = frame, s.tolerance = setting;  // the step is the error control's
  if (variant.linearized) use_linearised_step(s);
  return s;
}

struct Point {
  std::size_t variant;  // index into the variants
  double setting;       // h (s) for fixed steps, tolerance (m) for an error-controlled series
  Run run;
  double max_error = 0, rms_error = 0, energy_error = 0;
  bool resolved = false;  // error >= 100 x the reference's own error bound
};

// The implicit series' energy over a 10 s undamped swing at one step per frame: the stiff
// reference cloth (quick: 10 x 10, full: 32 x 32) with no damping at all, released level from
// two pins; its energy change as a fraction of m g L (its weight over its size, 1.28 J). The
// midpoint rule's discrete gradient keeps it to Newton's tolerance, BDF2 damps the stiff modes,
// backward Euler every mode; only the first is checked, the others are reported.
void energy_study(const BenchOptions& o, const std::vector<Variant>& variants, SuiteResult& result) {
  const int n = o.quick ? 10 : 32;
  const int frames = 600;
  Table table{"precision_energy",
              "precision: energy over a 10 s undamped swing of the stiff reference cloth at one step per frame",
              {{"scene"}, {"method"}, {"energy_change_of_mgL", 3}, {"wall_s", 3}, {"status"}}};
  const std::string scene = "undamped_2e3_" + std::to_string(n);
  nlohmann::json figures = nlohmann::json::object();
  double midpoint = NAN;  // the midpoint rule's change, NaN if it diverged
  for (const Variant& variant : variants) {
    if (!is_implicit(variant.method) || variant.adaptive()) continue;
    progress(o, "precision %s: %s, 10 s at one step per frame", scene.c_str(), variant.name.c_str());
    Simulation sim;
    sim.set_sleep(SleepSettings{false});
    const ClothId id = sim.add_cloth(scenes::swinging_cloth(n, 2e3, 0.13 / (double(n) * n), 0.0));
    sim.set_stepping(variant_stepping(variant, 1.0 / 60.0, 1.0 / 60.0));
    const double start = sim.energy(id).total();
    bool diverged = false;
    const auto began = std::chrono::steady_clock::now();
    for (int f = 0; f < frames && !diverged; ++f) diverged = !sim.advance(1.0 / 60.0).diverged.empty();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
    const double change = (sim.energy(id).total() - start) / (0.13 * 9.81 * 1.0);
    table.add({scene, variant.name, change, wall, std::string(diverged ? "diverged" : "ok")});
    figures[variant.name] = diverged ? nlohmann::json(nullptr) : nlohmann::json(change);
    if (variant.name == "implicit_midpoint" && !diverged) midpoint = change;
  }
  result.check(scene + ": the midpoint rule keeps the energy of the undamped swing within 1 % over 10 s",
               std::abs(midpoint) < 0.01, format_number(100 * midpoint, 3) + " % of m g L");
  result.tables.push_back(std::move(table));
  result.figures["energy_" + scene] = std::move(figures);
}

}  // namespace

SuiteResult precision_suite(const BenchOptions& o) {
  SuiteResult result;
  Table runs{"precision",
             "precision: every run (error against the RK4 reference at the horizon)",
             {{"scene"},
              {"method"},
              {"dt_s", 3},
              {"tolerance_m", 3},
              {"steps"},
              {"force_evaluations"},
              {"wall_s", 3},
              {"max_error_m", 3},
              {"rms_error_m", 3},
              {"energy_error_J", 3},
              {"max_strain", 3},
              {"status"}}};
  Table orders{"precision_orders",
               "precision: observed order of the fixed-step methods (slope over the four smallest resolved steps)",
               {{"scene"}, {"method"}, {"observed_order", 3}, {"theory"}, {"dt_from_s", 3}, {"dt_to_s", 3}}};
  // Steps per 0.01 s frame: h = 0.01 / n. The sweeps start where a method first takes a stable
  // step on these scenes and end where the error reaches the reference's resolution.
  const int top = o.quick ? 4 : 16;  // the quick sweep stops 4 times earlier
  const auto doubling = [](int from, int to) {
    std::vector<int> n;
    for (int k = from; k <= to; k *= 2) n.push_back(k);
    return n;
  };
  const std::vector<int> implicit_sweep = doubling(1, o.quick ? 8 : 128);  // from one step per frame
  const std::vector<double> dopri_tolerances =
      o.quick ? std::vector<double>{1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8}
              : std::vector<double>{1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11};
  // BDF2's steps shrink only as tol^(1/3): a millionth of its loosest tolerance is enough.
  const std::vector<double> bdf2_tolerances = o.quick ? std::vector<double>{1e-3, 1e-4, 1e-5, 1e-6}
                                                      : std::vector<double>{1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8};
  const std::vector<Variant> variants{{"explicit_euler", Method::explicit_euler, doubling(64, 1024 * top)},
                                      {"symplectic_euler", Method::symplectic_euler, doubling(32, 512 * top)},
                                      {"velocity_verlet", Method::velocity_verlet, doubling(32, 512 * top)},
                                      {"rk4", Method::rk4, doubling(16, 128 * top)},
                                      {"dopri5", Method::dopri5, {}, false, dopri_tolerances},
                                      {"backward_euler", Method::backward_euler, implicit_sweep},
                                      {"bdf2", Method::bdf2, implicit_sweep},
                                      {"bdf2_auto", Method::bdf2, {}, false, bdf2_tolerances},
                                      {"implicit_midpoint", Method::implicit_midpoint, implicit_sweep},
                                      {"linearized_euler_cg", Method::backward_euler, implicit_sweep, true}};
  Table targets{"precision_targets",
                "precision: cheapest run reaching each target max error (wall s per series; - : not reached)",
                {{"scene"}, {"target_m", 2}, {"cheapest"}, {"setting", 3}}};
  for (const Variant& variant : variants) targets.columns.push_back({variant.name + "_s", 3});
  const int reference_steps = o.quick ? 2048 : 8192;  // per frame
  const std::vector<double> target_errors{1e-2, 5e-3, 1e-3, 1e-4, 1e-6, 1e-8};

  nlohmann::json figures = nlohmann::json::object();
  for (const ReferenceScene& scene : reference_scenes(o.quick)) {
    const double frame = scene.horizon / scene.frames;
    progress(o, "precision %s: reference, RK4 at %d and %d steps per frame", scene.name.c_str(), reference_steps,
             reference_steps / 2);
    const Run reference = integrate(scene, fixed_step(Method::rk4, frame / reference_steps));
    const Run half = integrate(scene, fixed_step(Method::rk4, 2 * frame / reference_steps));
    const double p = scene.smooth ? 4.0 : 1.0;
    const double reference_error = distance_stats(reference.x, half.x).first / (std::pow(2.0, p) - 1.0);

    std::vector<Point> points;
    for (std::size_t v = 0; v < variants.size(); ++v) {
      const Variant& variant = variants[v];
      if (is_implicit(variant.method) && o.quick && !scene.implicit_in_quick) continue;
      if (variant.adaptive()) {
        for (double tol : variant.tolerances) points.push_back({v, tol, {}});
      } else {
        for (int n : variant.steps_per_frame) points.push_back({v, frame / n, {}});
      }
    }
    for (std::size_t k = 0; k < points.size(); ++k) {
      Point& pt = points[k];
      const Variant& variant = variants[pt.variant];
      progress(o, "precision %s: %s %s %.3g (%zu/%zu)", scene.name.c_str(), variant.name.c_str(),
               variant.adaptive() ? "tolerance" : "dt", pt.setting, k + 1, points.size());
      pt.run = integrate(scene, variant_stepping(variant, pt.setting, frame));
      std::tie(pt.max_error, pt.rms_error) = distance_stats(pt.run.x, reference.x);
      pt.energy_error = std::abs(pt.run.energy.total() - reference.energy.total());
      pt.resolved = !pt.run.diverged && std::isfinite(pt.max_error) && pt.max_error >= 100 * reference_error;
    }

    Plot plot{"precision_" + scene.name, "work-precision: " + scene.description, "wall time (s)",
              "max position error at t = " + format_number(scene.horizon, 3) + " s (m)"};
    nlohmann::json scene_figures{{"reference_error_m", reference_error}, {"orders", nlohmann::json::object()}};
    double smallest_plotted = INFINITY;
    for (std::size_t v = 0; v < variants.size(); ++v) {
      const Variant& variant = variants[v];
      const Method method = variant.method;
      Series series{variant.name};
      std::vector<double> hs, errors;  // resolved fixed steps, coarse to fine
      for (const Point& pt : points) {
        if (pt.variant != v) continue;
        const bool adaptive = variant.adaptive();
        runs.add({scene.name, variant.name, adaptive ? NAN : pt.setting, adaptive ? pt.setting : NAN,
                  static_cast<long>(pt.run.steps), static_cast<long>(pt.run.evaluations), pt.run.wall, pt.max_error,
                  pt.rms_error, pt.energy_error, pt.run.max_strain,
                  std::string(pt.run.diverged ? "diverged"
                              : !pt.resolved  ? "below reference resolution"
                                              : "ok")});
        if (!pt.resolved) continue;
        series.x.push_back(pt.run.wall);
        series.y.push_back(pt.max_error);
        smallest_plotted = std::min(smallest_plotted, pt.max_error);
        if (!adaptive) hs.push_back(pt.setting), errors.push_back(pt.max_error);
      }
      plot.series.push_back(std::move(series));
      if (variant.adaptive() || hs.size() < 3) continue;
      const std::size_t from = hs.size() > 4 ? hs.size() - 4 : 0;
      const std::vector<double> h_tail(hs.begin() + static_cast<long>(from), hs.end());
      const std::vector<double> e_tail(errors.begin() + static_cast<long>(from), errors.end());
      const double order = log_slope(h_tail, e_tail);
      orders.add(
          {scene.name, variant.name, order, static_cast<long>(method_order(method)), h_tail.front(), h_tail.back()});
      scene_figures["orders"][variant.name] = order;
    }
    scene_figures["smallest_plotted_error_m"] = smallest_plotted;
    result.plots.push_back(std::move(plot));

    // The cheapest measured run meeting each target.
    for (double target : target_errors) {
      std::vector<Cell> row{scene.name, target, std::string("-"), NAN};
      double best = INFINITY;
      for (std::size_t v = 0; v < variants.size(); ++v) {
        double cheapest = INFINITY, setting = NAN;
        for (const Point& pt : points)
          if (pt.variant == v && pt.resolved && pt.max_error <= target && pt.run.wall < cheapest)
            cheapest = pt.run.wall, setting = pt.setting;
        row.push_back(std::isfinite(cheapest) ? cheapest : NAN);  // NAN: not reached, shown as "-"
        if (cheapest < best) best = cheapest, row[2] = variants[v].name, row[3] = setting;
      }
      targets.add(std::move(row));
    }

    result.check(scene.name + ": reference error far below the smallest plotted error",
                 reference_error <= 0.01 * smallest_plotted,
                 format_number(reference_error, 3) + " m against " + format_number(smallest_plotted, 3) + " m");
    figures[scene.name] = std::move(scene_figures);
  }
  const nlohmann::json& swing = figures["swing"]["orders"];
  const double rk4_order = swing.value("rk4", NAN);
  result.check("swing: RK4 observed order within 4 +- 0.2", std::abs(rk4_order - 4.0) <= 0.2,
               format_number(rk4_order, 4));
  result.tables = {std::move(runs), std::move(orders), std::move(targets)};
  result.figures = std::move(figures);
  energy_study(o, variants, result);
  return result;
}

}  // namespace drape::bench
