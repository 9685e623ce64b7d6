#!/usr/bin/python3
"""Sweep the wind speed and record how far a hanging cloth is blown: one CSV row per speed.

A 1 m x 1 m canvas cloth hangs from its top edge in the x-y plane; viscous wind blows along +z.
For each speed the cloth is rebuilt flat and at rest, the wind set, and the world stepped for
--settle seconds of simulated time; the row holds the largest and the mean displacement out of
the plane (|z|, m) and how much the largest still changed over the last 0.25 s (m).

    /usr/bin/python3 protocol/python/examples/wind_sweep.py --speeds 0,1,2,4,8 --out wind.csv
"""
import argparse
import asyncio
import csv
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
import drape  # noqa: E402

SCENE = {
    "name": "wind sweep",
    "paused": True,
    "sleep": False,
    "cloths": [{"name": "sheet", "material": "canvas", "nx": 24, "ny": 24, "origin": [-0.5, 0.0, 0.0],
                "pins": "top_edge", "damping": 0.002}],
}
COEFFICIENT = 0.001  # N*s/m per particle: at 10 m/s the push is about the particle's weight


FIELDS = ["wind_speed_m_s", "max_deflection_m", "mean_deflection_m", "last_change_m"]


async def sweep(url, speeds, settle, out):
    """Steps the sheet at each speed and appends its row to the CSV file as soon as it is known."""
    async with drape.connect(url) as client:
        await client.load_scene(scene=SCENE)
        rate = client.hello["rate"]
        settle_frames = max(2, round(settle * rate))
        tail_frames = min(settle_frames - 1, max(1, round(0.25 * rate)))
        with open(out, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(FIELDS)
            for speed in speeds:
                await client.reset(0)
                await client.set_params(0, wind=drape.wind("viscous", velocity=[0, 0, speed], coefficient=COEFFICIENT))
                await client.step(settle_frames - tail_frames, wait=True)
                before = float(np.abs(client.positions(0)[:, 2]).max())
                await client.step(tail_frames, wait=True)
                z = np.abs(client.positions(0)[:, 2])
                writer.writerow([speed, float(z.max()), float(z.mean()), abs(float(z.max()) - before)])
                f.flush()
                print(f"wind {speed:6.2f} m/s: max deflection {z.max():.4f} m, mean {z.mean():.4f} m", flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", default="ws://127.0.0.1:8080/ws")
    parser.add_argument("--speeds", default="0,1,2,4,8", help="wind speeds, m/s, comma-separated")
    parser.add_argument("--settle", type=float, default=3.0, help="simulated seconds per speed")
    parser.add_argument("--out", default="wind_sweep.csv", help="CSV file to write")
    args = parser.parse_args()
    asyncio.run(sweep(args.url, [float(s) for s in args.speeds.split(",")], args.settle, args.out))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
