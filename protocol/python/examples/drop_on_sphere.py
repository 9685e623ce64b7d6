#!/usr/bin/python3
"""Drop a cloth onto a sphere, wait until it settles, and save its shape as a Wavefront OBJ.

Loads the server's `sphere` scene (a silk cloth above a sphere on the floor), runs it until
the cloth falls asleep (it came to rest) or --seconds of simulated time pass, then writes the
newest frame with the cloth's texture coordinates and triangles, and reports how close any
vertex came to the inside of the sphere.

    /usr/bin/python3 protocol/python/examples/drop_on_sphere.py --out draped.obj
"""
import argparse
import asyncio
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
import drape  # noqa: E402


def write_obj(path, positions, topology, time):
    """Vertices (m), texture coordinates and 1-based triangles of one cloth."""
    with open(path, "w") as f:
        f.write(f"# Drape cloth at t = {time:.6f} s\no cloth\n")
        np.savetxt(f, positions, fmt="v %.7g %.7g %.7g")
        np.savetxt(f, topology.uvs, fmt="vt %.6g %.6g")
        faces = np.repeat(topology.triangles + 1, 2, axis=1)  # v/vt pairs: the same index
        np.savetxt(f, faces, fmt="f %d/%d %d/%d %d/%d")


async def drop(url, seconds, out):
    async with drape.connect(url) as client:
        loaded = await client.load_scene(name="sphere")
        sphere = next(o for o in client.state["obstacles"] if o["shape"] == "sphere")
        cloth = client.cloth_ids[0]

        def settled():
            f = client.frames.get(cloth)
            return f if f is not None and f.index >= loaded["frame"] and (f.asleep or f.time >= seconds) else None

        frame = await client.wait_for(settled, timeout=seconds * 3 + 30)
        await client.pause()
        gap = np.linalg.norm(frame.positions - np.array(sphere["center"]), axis=1) - sphere["radius"]
        write_obj(out, frame.positions, client.topologies[cloth], frame.time)
        state = "at rest" if frame.asleep else "still moving"
        print(f"t = {frame.time:.2f} s ({state}); closest vertex {1000 * gap.min():+.2f} mm from the sphere's surface")
        print(f"wrote {out}: {frame.vertex_count} vertices, {len(client.topologies[cloth].triangles)} triangles")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", default="ws://127.0.0.1:8080/ws")
    parser.add_argument("--seconds", type=float, default=8.0, help="simulated seconds at most")
    parser.add_argument("--out", default="draped.obj", help="OBJ file to write")
    args = parser.parse_args()
    asyncio.run(drop(args.url, args.seconds, args.out))


if __name__ == "__main__":
    main()
