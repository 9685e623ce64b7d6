#!/usr/bin/python3
"""Switch integrators live on the same scene and print each one's energy and step cost.

A lightly damped canvas cloth swings from its top corners. The world is saved once; for every
integrator it is restored to that moment, switched, and stepped --frames frames. The table gives
the integrator steps per frame, the simulation thread's CPU time per frame (ms, from `stats`),
the total energy at the end and its change (J; the springs' damping removes some energy, the
rest is the method's error), and how far the final shape is from RK4's (m).

    /usr/bin/python3 protocol/python/examples/integrator_switch.py --frames 60
"""
import argparse
import asyncio
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
import drape  # noqa: E402

METHODS = ["explicit_euler", "symplectic_euler", "velocity_verlet", "rk4", "dopri5", "backward_euler", "bdf2",
           "implicit_midpoint"]
SCENE = {
    "name": "swing",
    "paused": True,
    "sleep": False,
    "cloths": [{"name": "canvas", "material": "canvas", "nx": 24, "ny": 24, "origin": [-0.5, 0.0, 0.0],
                "u_axis": [1, 0, 0], "v_axis": [0, 0.6, 0.8], "pins": "top_corners",
                "structural": {"damping": 0.01}, "shear": {"damping": 0.01}, "flex": {"damping": 0.005}}],
}


async def compare(url, frames):
    async with drape.connect(url) as client:
        await client.load_scene(scene=SCENE)
        await client.snapshot("start")
        results = {}
        for method in METHODS:
            await client.restore("start")
            await client.set_integrator(method)
            before = await client.next_stats()
            diverged_before = len(client.events)
            await client.step(frames, wait=True)
            after = await client.next_stats()
            cpu_ms = 1e3 * (after["cpu"]["sim_thread"] - before["cpu"]["sim_thread"]) / frames
            energy = after["cloths"][0]["energy"]["total"]
            results[method] = {
                "substeps": after["cloths"][0]["substeps"],
                "ms_per_frame": cpu_ms,
                "energy_start": before["cloths"][0]["energy"]["total"],
                "energy_end": energy,
                "diverged": len(client.events) > diverged_before,
                "positions": np.array(client.positions(0), dtype=np.float64),
            }
        reference = results["rk4"]["positions"]
        print(f"{'method':17} {'steps/frame':>11} {'ms/frame':>9} {'energy (J)':>11} {'change (J)':>11} {'vs rk4 (m)':>11}")
        for method, r in results.items():
            change = r["energy_end"] - r["energy_start"]
            off = np.abs(r["positions"] - reference).max()
            note = "  diverged" if r["diverged"] else ""
            print(f"{method:17} {r['substeps']:>11} {r['ms_per_frame']:>9.3f} {r['energy_end']:>11.5f} "
                  f"{change:>+11.2e} {off:>11.2e}{note}")
        return results


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", default="ws://127.0.0.1:8080/ws")
    parser.add_argument("--frames", type=int, default=60, help="frames stepped per integrator")
    args = parser.parse_args()
    asyncio.run(compare(args.url, args.frames))


if __name__ == "__main__":
    main()
