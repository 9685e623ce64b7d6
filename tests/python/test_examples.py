#!/usr/bin/python3
"""The example scripts of protocol/python/examples, run briefly, and what they produce checked."""
import csv
import pathlib
import subprocess
import tempfile
import unittest

import numpy as np

from drape_server import DRAPE, PYTHON, REPO, serving

EXAMPLES = REPO / "protocol" / "python" / "examples"


def run(script, *args, cwd):
    result = subprocess.run([PYTHON, str(EXAMPLES / script), *args], capture_output=True, text=True,
                            cwd=cwd, timeout=300)
    if result.returncode != 0:
        raise AssertionError(f"{script} failed:\n{result.stdout}\n{result.stderr}")
    return result.stdout


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


class Examples(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server_context = serving()
        cls.server = cls.server_context.__enter__()

    @classmethod
    def tearDownClass(cls):
        cls.server_context.__exit__(None, None, None)

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = pathlib.Path(self.tmp.name)

    def tearDown(self):
        self.tmp.cleanup()

    def test_wind_sweep_deflection_grows_with_the_wind(self):
        run("wind_sweep.py", "--url", self.server.url, "--speeds", "0,2,4", "--settle", "0.75", "--out", "wind.csv",
            cwd=self.dir)
        rows = read_csv(self.dir / "wind.csv")
        self.assertEqual([float(r["wind_speed_m_s"]) for r in rows], [0, 2, 4])
        deflection = [float(r["max_deflection_m"]) for r in rows]
        self.assertEqual(deflection[0], 0.0)  # no force out of the plane at all
        self.assertGreater(deflection[1], 0.01)
        self.assertGreater(deflection[2], deflection[1])

    def test_drop_on_sphere_writes_a_shape_that_rests_on_the_sphere(self):
        out = run("drop_on_sphere.py", "--url", self.server.url, "--seconds", "1.5", "--out", "draped.obj",
                  cwd=self.dir)
        self.assertIn("wrote draped.obj: 1600 vertices, 3042 triangles", out)
        lines = (self.dir / "draped.obj").read_text().splitlines()
        vertices = np.array([[float(v) for v in line.split()[1:]] for line in lines if line.startswith("v ")])
        faces = [line for line in lines if line.startswith("f ")]
        self.assertEqual(vertices.shape, (1600, 3))
        self.assertEqual(len(faces), 2 * 39 * 39)
        self.assertEqual(sum(line.startswith("vt ") for line in lines), 1600)
        # The sphere of the `sphere` scene: centre 0, radius 0.3 m. The cloth lies on it.
        distance = np.linalg.norm(vertices, axis=1) - 0.3
        self.assertGreater(distance.min(), -0.002)
        self.assertLess(distance.min(), 0.01)

    def test_integrator_switch_reports_every_method(self):
        out = run("integrator_switch.py", "--url", self.server.url, "--frames", "12", cwd=self.dir)
        rows = {line.split()[0]: line.split() for line in out.splitlines()[1:]}
        self.assertEqual(list(rows), ["explicit_euler", "symplectic_euler", "velocity_verlet", "rk4", "dopri5",
                                      "backward_euler", "bdf2", "implicit_midpoint"])
        self.assertEqual(rows["explicit_euler"][-1], "diverged")  # unstable for undamped springs, as documented
        self.assertEqual(float(rows["rk4"][5]), 0.0)  # rk4 against itself
        self.assertLess(float(rows["dopri5"][5]), 1e-4)
        self.assertLess(float(rows["velocity_verlet"][5]), float(rows["symplectic_euler"][5]))
        for method in ("backward_euler", "bdf2", "implicit_midpoint"):
            self.assertEqual(len(rows[method]), 6, method)  # no divergence
        # Backward Euler damps the swing: it loses more energy than the second-order methods.
        self.assertLess(float(rows["backward_euler"][4]), float(rows["bdf2"][4]))
        self.assertLess(float(rows["backward_euler"][4]), float(rows["implicit_midpoint"][4]))

    def test_parallel_sweep_collects_every_job(self):
        run("parallel_sweep.py", "--drape", DRAPE, "--stiffness", "500,2000", "--mass", "0.001,0.002", "--seconds",
            "2", "--jobs", "2", "--out", "sweep.csv", cwd=self.dir)
        rows = read_csv(self.dir / "sweep.csv")
        self.assertEqual(len(rows), 4)
        self.assertTrue(all(r["diverged"] == "False" for r in rows))
        for mass in ("0.001", "0.002"):
            soft, stiff = [float(r["max_strain"]) for r in rows if r["particle_mass_kg"] == mass]
            self.assertGreater(soft, stiff)  # stiffer springs stretch less under the same weight


if __name__ == "__main__":
    unittest.main()
