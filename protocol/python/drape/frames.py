"""Binary frames of the Drape protocol (PROTOCOL.md, section 5), decoded into numpy arrays.

One binary message holds the positions of one cloth at one frame: a 64-byte little-endian
header, then n x 3 float32 (``f32``) or n x 3 uint16 quantised between the header's bounds
(``q16``). Positions are in metres, time in seconds.
"""
from __future__ import annotations

import dataclasses
import struct
from typing import Iterator, Union

import numpy as np

MAGIC = b"DRPF"
VERSION = 1
HEADER_BYTES = 64
ENCODINGS = ("f32", "q16")  # by code: 0, 1
FLAG_DIVERGED = 1
FLAG_ASLEEP = 2

# magic, version, encoding, frame, cloth, time, vertex count, header bytes (offsets 0..31);
# bounds lo, hi (32..55); flags (56).
_HEADER = struct.Struct("<4sHHIIdII")
_FLAGS = struct.Struct("<I")

Buffer = Union[bytes, bytearray, memoryview]


class FrameError(ValueError):
    """A binary message that is not a valid version 1 Drape frame (a client must ignore it)."""


@dataclasses.dataclass(frozen=True)
class Frame:
    """One cloth at one frame.

    Attributes:
        index: the frame index (uint32; 0 is the world as loaded, +1 per published frame).
        cloth: the cloth id.
        time: simulation time at the end of the frame, s.
        flags: bit 0 diverged, bit 1 asleep.
        encoding: ``"f32"`` or ``"q16"``.
        lo, hi: float64 arrays of shape (3,), the float32 bounds of every position, m.
        positions: array of shape (n, 3), m. For f32 it is a read-only float32 view of the
            message (no copy); for q16, float64 values decoded as lo + q (hi - lo) / 65535,
            each within (hi - lo) / 131070 of the simulated position.
    """

    index: int
    cloth: int
    time: float
    flags: int
    encoding: str
    lo: np.ndarray
    hi: np.ndarray
    positions: np.ndarray

    @property
    def diverged(self) -> bool:
        """The cloth diverged during this frame; the positions are its last good ones."""
        return bool(self.flags & FLAG_DIVERGED)

    @property
    def asleep(self) -> bool:
        """The cloth is asleep (at rest); the server leaves it out of later frames."""
        return bool(self.flags & FLAG_ASLEEP)

    @property
    def vertex_count(self) -> int:
        return self.positions.shape[0]


def frame_bytes(encoding: int, n: int, header_bytes: int = HEADER_BYTES) -> int:
    """Size of a whole frame message of n vertices in encoding 0 (f32) or 1 (q16), bytes."""
    return header_bytes + (12 * n if encoding == 0 else (6 * n + 3) // 4 * 4)


def _check_header(data: Buffer, offset: int = 0):
    """The header fields at offset, checked as PROTOCOL.md requires of a client."""
    if len(data) - offset < HEADER_BYTES:
        raise FrameError(f"frame shorter than the {HEADER_BYTES}-byte header")
    magic, version, encoding, index, cloth, time, n, header_bytes = _HEADER.unpack_from(data, offset)
    if magic != MAGIC:
        raise FrameError("not a Drape frame (bad magic)")
    if version != VERSION:
        raise FrameError(f"frame of protocol version {version}; this client speaks {VERSION}")
    if encoding >= len(ENCODINGS):
        raise FrameError(f"unknown frame encoding {encoding}")
    if header_bytes < HEADER_BYTES or header_bytes % 4 != 0:
        raise FrameError(f"invalid header size {header_bytes}")
    return encoding, index, cloth, time, n, header_bytes


def decode_frame(data: Buffer) -> Frame:
    """Decodes one binary message (the whole message, nothing before or after it)."""
    encoding, index, cloth, time, n, header_bytes = _check_header(data)
    if len(data) != frame_bytes(encoding, n, header_bytes):
        raise FrameError(f"frame of {len(data)} bytes does not hold {n} vertices in {ENCODINGS[encoding]}")
    lo = np.frombuffer(data, "<f4", 3, 32).astype(np.float64)
    hi = np.frombuffer(data, "<f4", 3, 44).astype(np.float64)
    (flags,) = _FLAGS.unpack_from(data, 56)
    if encoding == 0:
        positions = np.frombuffer(data, "<f4", 3 * n, header_bytes).reshape(n, 3)
    else:
        q = np.frombuffer(data, "<u2", 3 * n, header_bytes).reshape(n, 3)
        positions = lo + q * ((hi - lo) / 65535.0)
    return Frame(index, cloth, time, flags, ENCODINGS[encoding], lo, hi, positions)


def read_frames(data: Buffer) -> Iterator[Frame]:
    """Splits a stream of frames written one after another (``drape run --out FILE``).

    Each frame's f32 positions are views of ``data`` (pass ``bytes`` or a ``memoryview`` of a
    file read whole); raises FrameError at the first invalid or truncated frame.
    """
    view = memoryview(data)
    offset = 0
    while offset < len(view):
        encoding, _, _, _, n, header_bytes = _check_header(view, offset)
        size = frame_bytes(encoding, n, header_bytes)
        if offset + size > len(view):
            raise FrameError(f"truncated frame at byte {offset}")
        yield decode_frame(view[offset : offset + size])
        offset += size
