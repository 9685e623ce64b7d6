#!/usr/bin/python3
"""Sweep structural stiffness and particle mass with headless `drape run` jobs in parallel.

Each job simulates a 1 m x 1 m cloth hanging from its top corners, with global damping so that
it comes to rest, for --seconds (its own scene file, no server) and reports with `drape run --json`; the jobs run --jobs at a time and one CSV
collects them: the sag (how far the lowest particle has dropped, m), the largest
structural strain, the energy (J) and the cost (ns per particle-step).

    /usr/bin/python3 protocol/python/examples/parallel_sweep.py --drape build/release/server/app/drape
"""
import argparse
import concurrent.futures
import csv
import itertools
import json
import os
import shutil
import subprocess
import tempfile


def run_case(drape, workdir, stiffness, mass, seconds):
    scene = {
        "name": f"k{stiffness:g}_m{mass:g}",
        "sleep": False,
        "cloths": [{"nx": 24, "ny": 24, "origin": [-0.5, 0.0, 0.0], "pins": "top_corners",
                    "structural": {"stiffness": stiffness}, "particle_mass": mass, "damping": 0.01}],
    }
    path = os.path.join(workdir, scene["name"] + ".json")
    with open(path, "w") as f:
        json.dump(scene, f)
    result = subprocess.run([drape, "run", "--scene", path, "--seconds", str(seconds), "--json", "--quiet"],
                            capture_output=True, text=True)
    summary = json.loads(result.stdout)
    cloth = summary["cloths"][0] if summary.get("cloths") else None
    return {
        "structural_k_N_m": stiffness,
        "particle_mass_kg": mass,
        "sag_m": -cloth["bounds"]["min"][1] if cloth else float("nan"),  # the bottom edge started at y = 0
        "max_strain": cloth["max_strain"] if cloth else float("nan"),
        "energy_J": cloth["energy"]["total"] if cloth else float("nan"),
        "ns_per_particle_step": summary.get("ns_per_particle_step", float("nan")),
        "diverged": bool(summary["diverged"]),
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drape", default=shutil.which("drape") or "build/release/server/app/drape")
    parser.add_argument("--stiffness", default="250,500,1000,2000,4000", help="structural k values, N/m")
    parser.add_argument("--mass", default="0.001,0.002", help="particle masses, kg")
    parser.add_argument("--seconds", type=float, default=4.0, help="simulated seconds per job")
    parser.add_argument("--jobs", type=int, default=os.cpu_count(), help="jobs at once")
    parser.add_argument("--out", default="sweep.csv", help="CSV file to write")
    args = parser.parse_args()
    cases = list(itertools.product([float(k) for k in args.stiffness.split(",")],
                                   [float(m) for m in args.mass.split(",")]))
    with tempfile.TemporaryDirectory() as workdir, concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        futures = [pool.submit(run_case, args.drape, workdir, k, m, args.seconds) for k, m in cases]
        rows = []
        for done, future in enumerate(concurrent.futures.as_completed(futures), 1):
            rows.append(future.result())
            print(f"[{done}/{len(cases)}] k = {rows[-1]['structural_k_N_m']:g} N/m, m = {rows[-1]['particle_mass_kg']:g}"
                  f" kg: sag {rows[-1]['sag_m']:.4f} m", flush=True)
    rows.sort(key=lambda r: (r["particle_mass_kg"], r["structural_k_N_m"]))
    with open(args.out, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
