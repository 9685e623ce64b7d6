#!/usr/bin/python3
"""`drape run --scene --out`: the frames file and the OBJ it writes, read back independently.

The drape binary comes from the DRAPE_BINARY environment variable (set by ctest).
"""
import os
import pathlib
import struct
import subprocess
import tempfile
import unittest

PROTOCOL = pathlib.Path(__file__).resolve().parents[2] / "protocol"
DRAPE = os.environ.get("DRAPE_BINARY", "drape")


def read_frames(data):
    """Splits a stream of binary frames, decoding each header (PROTOCOL.md, "Binary frames")."""
    frames = []
    offset = 0
    while offset < len(data):
        magic, version, encoding, frame, cloth, time, n, header_bytes = struct.unpack_from("<4sHHIIdII", data, offset)
        assert magic == b"DRPF"
        payload = 12 * n if encoding == 0 else (6 * n + 3) // 4 * 4
        positions = struct.unpack_from(f"<{3 * n}f", data, offset + header_bytes) if encoding == 0 else None
        frames.append({"frame": frame, "cloth": cloth, "time": time, "n": n, "version": version, "positions": positions})
        offset += header_bytes + payload
    assert offset == len(data)
    return frames


class RunOutput(unittest.TestCase):
    def run_drape(self, *args):
        result = subprocess.run([DRAPE, "run", "--quiet", *args], capture_output=True, text=True, timeout=300)
        self.assertEqual(result.returncode, 0, result.stderr + result.stdout)
        return result.stdout

    def test_frames_file_holds_every_frame_of_every_cloth(self):
        with tempfile.TemporaryDirectory() as tmp:
            out = pathlib.Path(tmp) / "run.drf"
            self.run_drape("--scene", str(PROTOCOL / "scenes/materials.json"), "--seconds", "0.5", "--out", str(out))
            frames = read_frames(out.read_bytes())
        self.assertEqual(len(frames), 4 * 31)  # the initial frame and 30 more, of 4 cloths
        self.assertEqual({f["cloth"] for f in frames}, {0, 1, 2, 3})
        self.assertTrue(all(f["n"] == 24 * 24 and f["version"] == 1 for f in frames))
        last = [f for f in frames if f["cloth"] == 0]
        self.assertEqual([f["frame"] for f in last], list(range(31)))
        self.assertAlmostEqual(last[-1]["time"], 0.5, places=9)
        # The knit cloth's pinned top corners stay where they were; the middle of its top edge
        # sags between them.
        knit = [f for f in frames if f["cloth"] == 2]
        first, final = knit[0]["positions"], knit[-1]["positions"]
        corner = 3 * (24 * 23)
        self.assertEqual(first[corner : corner + 3], final[corner : corner + 3])
        top_middle = 3 * (24 * 23 + 12)
        self.assertLess(final[top_middle + 1], first[top_middle + 1] - 0.01)

    def test_obj_has_the_cloths_vertices_uvs_and_triangles(self):
        with tempfile.TemporaryDirectory() as tmp:
            out = pathlib.Path(tmp) / "nail.obj"
            self.run_drape("--scene", str(PROTOCOL / "scenes/nail.json"), "--seconds", "0.2", "--out", str(out))
            lines = out.read_text().splitlines()
        vertices = [l for l in lines if l.startswith("v ")]
        faces = [l for l in lines if l.startswith("f ")]
        self.assertEqual(len(vertices), 32 * 32)
        self.assertEqual(len([l for l in lines if l.startswith("vt ")]), 32 * 32)
        self.assertEqual(len(faces), 2 * 31 * 31)
        indices = [int(part.split("/")[0]) for f in faces for part in f.split()[1:]]
        self.assertEqual((min(indices), max(indices)), (1, 32 * 32))

    def test_a_bad_scene_is_refused_with_its_reason(self):
        with tempfile.TemporaryDirectory() as tmp:
            scene = pathlib.Path(tmp) / "bad.json"
            scene.write_text('{"cloths": [{"nx": 4, "stiffness": 3}]}')
            result = subprocess.run([DRAPE, "run", "--scene", str(scene)], capture_output=True, text=True)
        self.assertEqual(result.returncode, 1)
        self.assertIn("cloths[0].stiffness: unknown field", result.stderr)


if __name__ == "__main__":
    unittest.main()
