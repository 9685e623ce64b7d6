#!/usr/bin/python3
"""`drape serve --record LOG` then `drape run --replay LOG`: the replay reproduces the frames a
client received from the served run bit for bit, and a changed log is caught at its first
differing frame."""
import asyncio
import hashlib
import json
import pathlib
import subprocess
import tempfile
import unittest

from drape_server import DRAPE, serving

import drape


def digest(frame):
    """What a frame shows: its index, time and float32 positions, hashed."""
    h = hashlib.sha256()
    h.update(f"{frame.index} {frame.cloth} {frame.time!r}".encode())
    h.update(frame.positions.astype("<f4").tobytes())
    return h.hexdigest()


async def run_frames(client, frames):
    """Lets the served world run for `frames` more frames (whatever the machine's speed)."""
    await client.wait_frame(client.frame_index + frames)


async def drive(url, received):
    """Changes the world in every way the log must capture while keeping what arrives."""

    async def keep_frames(client):
        async for frame in client.iter_frames(max_queued=100000):
            received[(frame.index, frame.cloth)] = digest(frame)

    async with drape.connect(url) as client:
        keeper = asyncio.ensure_future(keep_frames(client))
        await client.next_frame()
        await client.set_params(wind=drape.wind("viscous", velocity=[0, 0, 3], coefficient=0.01))
        await client.grab(0, 31 * 32 + 16, target=[0.0, 0.4, 0.4])
        await run_frames(client, 9)
        await client.grab(0, 31 * 32 + 16, target=[0.2, 0.5, 0.6])
        await client.add_obstacle("box", center=[0.3, -0.6, 0.2], half_extents=[0.3, 0.1, 0.3])
        await run_frames(client, 9)
        await client.release(0, 31 * 32 + 16)
        paused = await client.pause()
        await client.wait_frame(paused["frame"])  # published before the next change is applied
        changed = await client.set_material("silk")  # a change while paused: a frame that does not advance
        await client.wait_frame(changed["frame"])
        await client.step(6, wait=True)
        await client.snapshot("mid")
        await client.resume()
        await run_frames(client, 9)
        await client.restore("mid")
        await client.set_integrator("dopri5", tolerance=1e-5)
        cloth = await client.add_cloth(nx=12, ny=10, origin=[1.2, 0.5, 0], pins="top_edge", material="knit")
        await run_frames(client, 9)
        await client.remove_cloth(cloth)
        await client.load_scene("slide")  # by name: the log keeps the scene itself
        await run_frames(client, 18)
        await client.pause()
        keeper.cancel()


class Replay(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = pathlib.Path(self.tmp.name)
        self.log = self.dir / "run.log"
        self.received = {}
        with serving("--record", str(self.log), "--threads", "2") as server:
            asyncio.run(drive(server.url, self.received))
        self.assertEqual(server.process.returncode, 0)

    def tearDown(self):
        self.tmp.cleanup()

    def replay(self, log, *args):
        return subprocess.run(
            [DRAPE, "run", "--replay", str(log), *args], capture_output=True, text=True, timeout=300
        )

    def test_replay_reproduces_every_received_frame_bit_for_bit(self):
        out = self.dir / "replay.drf"
        result = self.replay(self.log, "--out", str(out), "--threads", "1")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("every frame matches the recorded run bit for bit", result.stdout)
        replayed = {(f.index, f.cloth): digest(f) for f in drape.read_frames(out.read_bytes())}
        self.assertGreater(len(self.received), 60)
        mismatched = [key for key, value in self.received.items() if replayed.get(key) != value]
        self.assertEqual(mismatched, [])
        # The log recorded frames that did not advance (changes while paused).
        entries = [json.loads(line) for line in self.log.read_text().splitlines()[1:]]
        holds = [e for e in entries if "frame" in e and not e["advanced"] and e["frame"] > 0]
        self.assertGreaterEqual(len(holds), 2)
        self.assertTrue(any("load_scene" in e for e in entries))

    def test_a_changed_log_fails_at_its_first_differing_frame(self):
        lines = self.log.read_text().splitlines()
        at = next(k for k, line in enumerate(lines) if '"set_params"' in line)
        command = json.loads(lines[at])
        command["command"]["wind"]["velocity"] = [0, 0, 3.001]
        lines[at] = json.dumps(command)
        first_frame_after = next(json.loads(line)["frame"] for line in lines[at:] if line.startswith('{"advanced"'))
        changed = self.dir / "changed.log"
        changed.write_text("\n".join(lines) + "\n")
        result = self.replay(changed)
        self.assertEqual(result.returncode, 3, result.stdout + result.stderr)
        self.assertIn(f"frame {first_frame_after} differs from the recorded run", result.stderr)

    def test_an_unreadable_log_is_refused(self):
        bad = self.dir / "bad.log"
        bad.write_text('{"drape_log": 7}\n')
        result = self.replay(bad)
        self.assertEqual(result.returncode, 1)
        self.assertIn("bad.log:1: not a version 1 Drape run log", result.stderr)


if __name__ == "__main__":
    unittest.main()
