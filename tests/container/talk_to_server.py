#!/usr/bin/python3
"""Talks to a running `drape serve` with Drape's Python client, as the container test's last check.

usage: talk_to_server.py ws://HOST:PORT/ws

On the built-in scene (one 32 x 32 cloth): connects (version handshake, state, topology),
receives 10 frames with increasing indices, sends a `set_params` and waits for the first frame
that shows it, and checks that a bad value is refused with `out_of_range`. Exits 0 on success,
1 with a message otherwise.
"""
import asyncio
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "protocol" / "python"))
import drape  # noqa: E402

FRAMES = 10
DEADLINE = 20.0  # s for the whole conversation


class Failure(Exception):
    pass


async def talk(url):
    async with drape.connect(url) as client:
        topology = client.topologies[client.cloth_ids[0]]
        if (topology.nx, topology.ny) != (32, 32):
            raise Failure(f"the built-in cloth is {topology.nx} x {topology.ny}, not 32 x 32")
        indices = []
        async for frame in client.iter_frames():
            if frame.positions.shape != (32 * 32, 3):
                raise Failure(f"frame {frame.index} has positions of shape {frame.positions.shape}")
            indices.append(frame.index)
            if len(indices) == FRAMES:
                break
        if any(b <= a for a, b in zip(indices, indices[1:])):
            raise Failure(f"frame indices do not increase: {indices}")
        reply = await client.set_params(gravity=[0, -1, 0])
        shown = await client.wait_frame(reply["frame"])
        try:
            await client.set_params(damping=-1)
            raise Failure("a negative damping was accepted")
        except drape.CommandError as refused:
            if refused.code != "out_of_range":
                raise Failure(f"a negative damping was refused with {refused.code}, not out_of_range")
        print(f"talk_to_server: {FRAMES} frames ({indices[0]}..{indices[-1]}), set_params shown in frame "
              f"{shown.index}, a bad value refused")


def main():
    if len(sys.argv) != 2:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    try:
        asyncio.run(asyncio.wait_for(talk(sys.argv[1]), DEADLINE))
    except Failure as e:
        print(f"talk_to_server: {e}", file=sys.stderr)
        return 1
    except asyncio.TimeoutError:
        print(f"talk_to_server: no complete conversation within {DEADLINE} s", file=sys.stderr)
        return 1
    except (OSError, drape.DrapeError) as e:
        print(f"talk_to_server: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
