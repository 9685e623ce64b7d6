#!/usr/bin/python3
"""`drape bench SUITE --quick --json`: the accuracy and stability figures it reports, checked here
independently of its own checks (never a timing), and the files it writes."""
import csv
import json
import pathlib
import subprocess
import tempfile
import unittest
import xml.etree.ElementTree as ElementTree

from drape_server import DRAPE

SVG = "{http://www.w3.org/2000/svg}"


class Bench(unittest.TestCase):
    def run_suite(self, suite):
        with tempfile.TemporaryDirectory() as out:
            result = subprocess.run([DRAPE, "bench", suite, "--quick", "--json", "--out", out], capture_output=True,
                                    text=True, timeout=600)
            report = json.loads(result.stdout)  # stdout holds the JSON object and nothing else
            files = {pathlib.Path(f).name: pathlib.Path(f).read_text() for f in report["suites"][suite]["files"]}
        failed = [c for c in report["suites"][suite]["checks"] if not c["passed"]]
        self.assertEqual(failed, [])
        self.assertEqual(result.returncode, 0, result.stderr[-2000:])
        self.assertTrue(report["passed"] and report["quick"])
        return report["suites"][suite], files

    def check_files(self, suite, files):
        for name, text in files.items():
            if name.endswith(".csv"):
                rows = list(csv.DictReader(text.splitlines()))
                self.assertEqual(len(rows), len(suite["tables"][name.removesuffix(".csv")]), name)
            else:
                svg = ElementTree.fromstring(text)
                self.assertEqual(svg.tag, SVG + "svg")
                # Markers, or (outlines drawn without them) lines.
                self.assertGreaterEqual(len(svg.findall(f".//{SVG}circle")) + len(svg.findall(f".//{SVG}polyline")), 3,
                                        name)

    def test_fabric(self):
        suite, files = self.run_suite("fabric")
        self.check_files(suite, files)
        strips = suite["tables"]["fabric_cantilever"]
        self.assertEqual({r["preset"] for r in strips} >= {"canvas", "silk", "denim", "jersey"}, True)
        by_case = {}
        for r in strips:
            # The standard's procedure: the overhang is read where its chord makes 41.5 degrees.
            self.assertAlmostEqual(r["angle_deg"], 41.5, delta=0.06, msg=r)
            self.assertAlmostEqual(r["bending_length_cm"], r["overhang_cm"] / 2, delta=1e-9)
            by_case.setdefault((r["preset"], r["strip"]), {})[r["cells"]] = r["error_percent"]
        for case, errors in by_case.items():
            # Converging at first order: doubling the cells halves the error, every fabric alike.
            self.assertLess(abs(errors[32]), abs(errors[16]), case)
            self.assertAlmostEqual(errors[16] / errors[32], 2.0, delta=0.3, msg=case)
            self.assertLess(abs(errors[32]), 12.0, case)
        for r in suite["tables"]["fabric_resolution"]:
            self.assertLess(r["distance_mm"], 30.0, r)  # hanging 1 m squares, 16^2 to 64^2
        # The drape test: stiff canvas hardly droops, silk falls into folds around the support.
        drape = {r["preset"]: r for r in suite["tables"]["fabric_drape"]}
        self.assertEqual(set(drape), {"canvas", "silk"})
        self.assertGreater(drape["canvas"]["drape_coefficient"], 0.7)
        self.assertLess(drape["silk"]["drape_coefficient"], 0.4)
        self.assertGreater(drape["canvas"]["bending_length_cm"], drape["silk"]["bending_length_cm"])
        self.assertGreaterEqual(drape["silk"]["nodes"], 4)
        self.assertIn("fabric_drape_silk.svg", files)
        outline = ElementTree.fromstring(files["fabric_drape_silk.svg"])
        self.assertEqual(len(outline.findall(f".//{SVG}polyline")), 3)  # specimen, support, the shadow
        lowest = {r["cloth"]: r["lowest_point_m"] for r in suite["tables"]["fabric_materials"]}
        self.assertEqual(set(lowest), {"canvas", "silk", "knit", "rubber"})
        self.assertGreater(max(lowest.values()) - min(lowest.values()), 0.05)

    def test_precision(self):
        suite, files = self.run_suite("precision")
        self.check_files(suite, files)
        self.assertIn("precision_swing.svg", files)
        orders = {(r["scene"], r["method"]): r["observed_order"] for r in suite["tables"]["precision_orders"]}
        self.assertAlmostEqual(orders[("swing", "rk4")], 4.0, delta=0.2)
        self.assertAlmostEqual(orders[("gust", "rk4")], 4.0, delta=0.2)
        self.assertAlmostEqual(orders[("swing", "velocity_verlet")], 2.0, delta=0.15)  # damping and wind too
        self.assertAlmostEqual(orders[("gust", "velocity_verlet")], 2.0, delta=0.15)
        self.assertAlmostEqual(orders[("swing", "symplectic_euler")], 1.0, delta=0.15)
        self.assertAlmostEqual(orders[("swing", "explicit_euler")], 1.0, delta=0.15)
        runs = suite["tables"]["precision"]
        for scene in {r["scene"] for r in runs}:
            plotted = [r["max_error_m"] for r in runs if r["scene"] == scene and r["status"] == "ok"]
            self.assertLessEqual(suite["figures"][scene]["reference_error_m"], 0.01 * min(plotted), scene)
        # Halving RK4's step on the smooth swing divides its error by about 16.
        rk4 = [r for r in runs if r["scene"] == "swing" and r["method"] == "rk4" and r["status"] == "ok"]
        for coarse, fine in zip(rk4[-3:], rk4[-2:]):
            self.assertAlmostEqual(coarse["max_error_m"] / fine["max_error_m"], 16.0, delta=4.0)
        # Every target is reached on the smooth soft scenes, by some method.
        for row in suite["tables"]["precision_targets"]:
            if row["scene"] in ("swing", "gust"):
                self.assertNotEqual(row["cheapest"], "-", row)
        # The implicit methods (and the linearised step) on the swing, from one step per 0.01 s
        # frame to eight (short of their asymptotic orders, which the core's convergence test
        # measures): each one's error
        # falls with every halving of the step, and the second-order methods' stay below
        # backward Euler's at every step.
        implicit = {m: sorted((r for r in runs if r["scene"] == "swing" and r["method"] == m), key=lambda r: -r["dt_s"])
                    for m in ("backward_euler", "bdf2", "implicit_midpoint", "linearized_euler_cg")}
        for method, rows in implicit.items():
            errors = [r["max_error_m"] for r in rows]
            self.assertEqual(len(errors), 4, method)
            self.assertEqual(errors, sorted(errors, reverse=True), method)
        for method in ("bdf2", "implicit_midpoint"):
            for second, first in zip(implicit[method], implicit["backward_euler"]):
                self.assertLess(second["max_error_m"], first["max_error_m"], (method, second["dt_s"]))
        # BDF2 under its error control (bdf2_auto: steps of at most a frame, a sweep of
        # tolerances): tighter tolerances take more steps, for a smaller error on the swing (at
        # 1e-6 about that of fixed steps of 1/8 frame, in fewer steps).
        auto = sorted((r for r in runs if r["scene"] == "swing" and r["method"] == "bdf2_auto"),
                      key=lambda r: -r["tolerance_m"])
        self.assertEqual(len(auto), 4)
        self.assertEqual([r["steps"] for r in auto], sorted(r["steps"] for r in auto))
        self.assertLess(4 * auto[-1]["max_error_m"], auto[0]["max_error_m"])
        self.assertLess(auto[-1]["steps"], implicit["bdf2"][-1]["steps"])
        self.assertLess(auto[-1]["max_error_m"], 1.1 * implicit["bdf2"][-1]["max_error_m"])
        # The stiff cloth: the implicit methods step it at one step per frame without diverging.
        stiff = [r for r in runs if r["scene"].startswith("stiff_")]
        self.assertTrue(stiff)
        for method in ("backward_euler", "bdf2", "implicit_midpoint", "linearized_euler_cg"):
            coarsest = max((r for r in stiff if r["method"] == method), key=lambda r: r["dt_s"])
            self.assertAlmostEqual(coarsest["dt_s"], 1 / 60, delta=1e-9)
            self.assertNotEqual(coarsest["status"], "diverged", coarsest)
        # The production solvers' linearised step, on the same diagram: two force evaluations a
        # step (at its start and after its one update), fewer than backward Euler's converged
        # iteration takes.
        for row in (r for r in stiff if r["method"] == "linearized_euler_cg"):
            converged = next(r for r in stiff if r["method"] == "backward_euler" and r["dt_s"] == row["dt_s"])
            self.assertLess(row["force_evaluations"], converged["force_evaluations"], row["dt_s"])
            self.assertLessEqual(row["force_evaluations"], 2 * row["steps"] + 1, row)
        # 10 s of the undamped stiff cloth at one step per frame: the midpoint rule keeps its
        # energy, BDF2 loses some (its stiff modes'), backward Euler more (every mode's).
        energy = {r["method"]: r for r in suite["tables"]["precision_energy"]}
        self.assertEqual(set(energy), {"backward_euler", "bdf2", "implicit_midpoint", "linearized_euler_cg"})
        self.assertTrue(all(r["status"] == "ok" for r in energy.values()), energy)
        change = {m: r["energy_change_of_mgL"] for m, r in energy.items()}
        self.assertLess(abs(change["implicit_midpoint"]), 0.01)
        self.assertLess(change["backward_euler"], change["bdf2"])
        self.assertLess(change["bdf2"], 0.0)
        self.assertLessEqual(change["linearized_euler_cg"], 0.0)  # never a gain

    def test_stability(self):
        suite, files = self.run_suite("stability")
        self.check_files(suite, files)
        theory = {"symplectic_euler": 2.0, "velocity_verlet": 2.0, "rk4": 2.0 * 2.0**0.5, "dopri5": 0.997}
        # Just beyond its limit dopri5 grows by only about 1e-5 per step, which a quick run of
        # 1000 steps sees from omega h = 1.04 on: its band is one-sided.
        band = {"symplectic_euler": (0.97, 1.03), "velocity_verlet": (0.97, 1.03), "rk4": (0.97, 1.03), "dopri5": (1.0, 1.06)}
        for row in suite["tables"]["stability"]:
            with self.subTest(method=row["method"], k=row["k_N_m"], m=row["mass_kg"]):
                # bisected to 0.5 %: the estimate may reach the bracket's stable end, never pass it
                self.assertLessEqual(row["estimate_over_bisected"], 1.005)
                self.assertGreaterEqual(row["estimate_over_bisected"], 0.85)
                # the bisected limit is theory's, on the cloth's exact highest frequency
                lo, hi = band[row["method"]]
                self.assertGreaterEqual(row["omega_exact_h"], lo * theory[row["method"]])
                self.assertLessEqual(row["omega_exact_h"], hi * theory[row["method"]])
        # The implicit methods: stable at every step up to a frame, in every cell of the grid.
        cells = {(r["k_N_m"], r["mass_kg"]) for r in suite["tables"]["stability"]}
        implicit = suite["tables"]["stability_implicit"]
        self.assertEqual({(r["method"], r["k_N_m"], r["mass_kg"]) for r in implicit},
                         {(m, k, mass) for m in ("backward_euler", "bdf2", "implicit_midpoint") for k, mass in cells})
        for row in implicit:
            if row["method"] != "implicit_midpoint":
                self.assertEqual(row["steps_stable"], row["steps_tried"], row)
        # The midpoint rule: reported, and any Newton failure it has is recovered, never silent.
        self.assertEqual(suite["figures"]["implicit_midpoint_unstable_cells"],
                         sum(1 for r in implicit if r["method"] == "implicit_midpoint" and r["steps_stable"] < r["steps_tried"]))
        auto, midpoint, control = suite["tables"]["stability_stress"]
        self.assertEqual(midpoint["mode"], "auto, implicit midpoint")
        self.assertGreater(midpoint["scenes"], 0)
        self.assertEqual(midpoint["recovered"], midpoint["divergences_detected"])
        self.assertEqual(midpoint["undetected"], 0)
        self.assertEqual((auto["mode"], auto["divergences_detected"], auto["undetected"]), ("auto", 0, 0))
        self.assertGreaterEqual(auto["scenes"] + midpoint["scenes"], 200)
        self.assertEqual(control["scenes_diverged"], control["scenes"])
        self.assertEqual(control["recovered"], control["divergences_detected"])
        self.assertEqual(control["undetected"], 0)

    def test_throughput(self):
        suite, files = self.run_suite("throughput")
        self.check_files(suite, files)
        rows = suite["tables"]["throughput"]
        self.assertEqual(len(rows), 3 * 2 * 2 * 2)  # quick: 3 sizes, 2 methods, 1 and 2 threads, plain and loaded
        self.assertTrue(all(r["ns_per_particle_step"] > 0 and r["realtime_factor"] > 0 for r in rows))
        self.assertEqual({r["n"] for r in rows}, {16, 64, 128})
        # the same step h for every method and thread count of a scene: half of RK4's estimate
        for n in (16, 64, 128):
            for scene in ("plain", "loaded"):
                self.assertEqual(len({r["h_s"] for r in rows if r["n"] == n and r["scene"] == scene}), 1)
        self.assertEqual(set(suite["figures"]["growth_exponent"]), {"rk4", "symplectic_euler"})
        self.assertGreater(suite["figures"]["bandwidth_GB_s"]["1t"], 0.1)

    def test_skip(self):
        suite, files = self.run_suite("skip")
        self.check_files(suite, files)
        rows = {r["scene"]: r for r in suite["tables"]["skip"]}
        n2 = 64 * 64  # quick: 64 x 64 particles
        for scene, row in rows.items():
            with self.subTest(scene=scene):
                self.assertLess(row["work_skipped"], row["work_not_skipped"])
                self.assertGreater(row["ms_per_frame_skipped"], 0)
                if scene == "at rest":  # asleep: not stepped, and no further than 1 mm from awake
                    self.assertEqual(row["work_skipped"], 0)
                    self.assertLessEqual(row["max_difference_m"], 1e-3)
                elif scene == "a cloth falling onto another":
                    # contact intervals: while it falls, a contact pass every few steps instead
                    # of one per step; landed, no further than 1 mm from a pass after every step
                    self.assertLess(2 * row["work_skipped"], row["work_not_skipped"])
                    self.assertLessEqual(row["max_difference_m"], 1e-3)
                elif scene != "no client connected":  # the skips of the core change no bit
                    self.assertEqual(row["max_difference_m"], 0)
        for scene in ("no wind, damped springs", "no wind, undamped springs", "8 obstacles far from the cloth",
                      "no client connected", "hanging cloth, self-collision on", "two cloths 1 m apart"):
            self.assertEqual(rows[scene]["work_skipped"], 0, scene)
        # the integrator updates only free particles: n - 1 of n rows, then half the cloth
        top_edge = rows["top edge pinned"]
        self.assertAlmostEqual(top_edge["work_skipped"] / top_edge["work_not_skipped"], 63 / 64, places=9)
        half = rows["upper half pinned"]
        self.assertAlmostEqual(half["work_skipped"] / half["work_not_skipped"], 0.5, places=9)
        # without culling, each of the 8 obstacles is tested against every free particle, each step
        self.assertGreaterEqual(rows["8 obstacles far from the cloth"]["work_not_skipped"], 8 * (n2 - 2))
        # both encodings of one frame: a 64-byte header each, and 12 (f32) and 6 (q16) bytes a particle
        self.assertEqual(rows["no client connected"]["work_not_skipped"], 2 * 64 + 18 * n2)

    def test_contact(self):
        suite, files = self.run_suite("contact")
        self.check_files(suite, files)
        self.assertEqual(set(files), {"contact.csv", "contact_cost.svg", "contact_tunnelling.csv",
                                      "contact_tunnelling.svg"})
        rows = {r["scene"]: r for r in suite["tables"]["contact"]}
        self.assertEqual(set(rows), {"hanging", "fold", "stack", "twist", "spin"})
        for row in rows.values():  # no features within twice the thickness: infinitely far, null in JSON
            if row["min_distance_over_thickness"] is None:
                row["min_distance_over_thickness"] = float("inf")
        for scene, row in rows.items():
            with self.subTest(scene=scene):
                self.assertEqual((row["intersecting_pairs_max"], row["failures"]), (0, 0))
                self.assertGreaterEqual(row["min_distance_over_thickness"], 0.5)
                self.assertGreater(row["min_distance_over_thickness"], 0)  # apart, not touching
                self.assertGreater(row["ms_per_frame_on"], 0)
                self.assertEqual(row["particles"], (4 if scene == "stack" else 1) * row["n"] ** 2)
        # The hanging cloth never touches itself; the fold and the stack do, and without contact
        # they pass through themselves and each other.
        self.assertEqual(rows["hanging"]["contacts_per_frame"], 0)
        for scene in ("fold", "stack", "twist"):
            self.assertGreater(rows[scene]["contacts_per_frame"], 0, scene)
            self.assertGreater(rows[scene]["intersecting_pairs_without_contact"], 0, scene)
        speeds = [r["speed_m_per_s"] for r in suite["tables"]["contact_tunnelling"]]
        self.assertEqual(speeds, [1, 5, 10, 20])
        for row in suite["tables"]["contact_tunnelling"]:
            with self.subTest(speed=row["speed_m_per_s"]):
                self.assertEqual((row["intersecting_pairs_max"], row["failures"]), (0, 0))
                self.assertGreaterEqual(row["min_distance_over_thickness"], 0.5)
                self.assertGreater(row["contacts"], 0)

    def test_contact_runs_only_the_chosen_scenes(self):
        with tempfile.TemporaryDirectory() as out:
            result = subprocess.run([DRAPE, "bench", "contact", "--quick", "--json", "--out", out, "--scene",
                                     "tunnelling"], capture_output=True, text=True, timeout=600)
        self.assertEqual(result.returncode, 0, result.stderr[-2000:])
        suite = json.loads(result.stdout)["suites"]["contact"]
        self.assertEqual(suite["tables"]["contact"], [])
        self.assertEqual([r["speed_m_per_s"] for r in suite["tables"]["contact_tunnelling"]], [1, 5, 10, 20])
        # --size runs the chosen scenes at other sizes, in the order given.
        with tempfile.TemporaryDirectory() as out:
            result = subprocess.run([DRAPE, "bench", "contact", "--quick", "--json", "--out", out, "--scene", "fold",
                                     "--size", "10", "--size", "8"], capture_output=True, text=True, timeout=600)
        self.assertEqual(result.returncode, 0, result.stderr[-2000:])
        rows = json.loads(result.stdout)["suites"]["contact"]["tables"]["contact"]
        self.assertEqual([(r["scene"], r["n"], r["particles"]) for r in rows], [("fold", 10, 100), ("fold", 8, 64)])
        # --test runs only the chosen tests of the fabric suite, --size the drape test's resolutions.
        with tempfile.TemporaryDirectory() as out:
            result = subprocess.run([DRAPE, "bench", "fabric", "--quick", "--json", "--out", out, "--test", "drape",
                                     "--size", "17"], capture_output=True, text=True, timeout=600)
        self.assertEqual(result.returncode, 0, result.stderr[-2000:])
        tables = json.loads(result.stdout)["suites"]["fabric"]["tables"]
        self.assertEqual(list(tables), ["fabric_drape"])
        self.assertEqual([(r["preset"], r["n"]) for r in tables["fabric_drape"]], [("canvas", 17), ("silk", 17)])
        # Another suite has no scenes to choose; an unknown scene is not one of the contact suite's.
        for arguments, message in ((["skip", "--scene", "fold"], "contact suite only"),
                                   (["skip", "--size", "64"], "the contact suite and the fabric drape test only"),
                                   (["skip", "--test", "drape"], "fabric suite only"),
                                   (["contact", "--size", "2"], "--size"),
                                   (["contact", "--scene", "flag"], "flag")):
            refused = subprocess.run([DRAPE, "bench", *arguments, "--out", out], capture_output=True, text=True,
                                     timeout=60)
            self.assertNotEqual(refused.returncode, 0)
            self.assertIn(message, refused.stderr)

    def test_stream(self):
        suite, files = self.run_suite("stream")
        self.check_files(suite, files)
        throughput, latency = suite["tables"]["stream_throughput"], suite["tables"]["stream_latency"]
        cases = {(r["cloth"], r["encoding"], r["clients"]) for r in throughput}
        self.assertEqual(cases, {(c, e, k) for c in ("64x64", "256x256") for e in ("f32", "q16") for k in (1, 10)})
        self.assertEqual({(r["cloth"], r["encoding"], r["clients"]) for r in latency}, cases)
        for r in throughput:
            with self.subTest(case=(r["cloth"], r["encoding"], r["clients"])):
                n2 = int(r["cloth"].split("x")[0]) ** 2
                # a 64-byte header, then 3 floats (f32) or 3 uint16 (q16) per particle
                self.assertEqual(r["frame_bytes"], 64 + (12 if r["encoding"] == "f32" else 6) * n2)
                self.assertGreater(r["fps_min"], 0)
        for r in latency:
            with self.subTest(case=(r["cloth"], r["encoding"], r["clients"])):
                self.assertEqual((r["samples"], r["failures"]), (30, 0))
                # the frame that shows a change follows the change's reply on the same connection
                self.assertGreaterEqual(r["p50_ms"], r["reply_p50_ms"])
                self.assertGreater(r["reply_p50_ms"], 0)


if __name__ == "__main__":
    unittest.main()
