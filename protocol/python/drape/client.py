"""An asyncio client of a Drape server (PROTOCOL.md): commands, replies, state and frames.

    import asyncio, drape

    async def main():
        async with drape.connect("ws://127.0.0.1:8080/ws") as client:
            reply = await client.set_params(wind=drape.wind("viscous", velocity=[0, 0, 3], coefficient=0.01))
            frame = await client.wait_frame(reply["frame"])
            print(frame.positions.max(axis=0))   # numpy (n, 3), m

    asyncio.run(main())

The client keeps the scene in sync from the server's messages: ``state`` (the latest state
message), ``topologies``, ``frames`` (the newest frame of each cloth), ``stats`` and ``events``.
Every command helper sends one command with a fresh id and returns its reply (a dict with
``frame``, the index of the first frame that reflects it, and the fields of PROTOCOL.md 6.3);
a refused command raises CommandError with the server's code. Units: m, s, kg, N/m, N*s/m.
"""
from __future__ import annotations

import asyncio
import dataclasses
import itertools
import json
from typing import Any, AsyncIterator, Callable, Dict, List, Optional, Sequence

import numpy as np
import websockets

from .frames import Frame, FrameError, decode_frame

SUBPROTOCOL = "drape.1"
VERSION = 1
CLOSE_VERSION_MISMATCH = 4001

Vector = Sequence[float]


class DrapeError(Exception):
    """Base of the errors this client raises."""


class CommandError(DrapeError):
    """The server refused a command; nothing was changed (PROTOCOL.md, section 7).

    Attributes: ``code`` (such as ``"out_of_range"``), ``message`` (readable), ``field`` (the
    path of the field to blame, or None), ``command`` (the command's type), ``reply`` (all of it).
    """

    def __init__(self, reply: Dict[str, Any]):
        self.reply = reply
        self.code: str = reply.get("code", "")
        self.message: str = reply.get("message", "")
        self.field: Optional[str] = reply.get("field")
        self.command: Optional[str] = reply.get("command")
        super().__init__(f"{self.command or 'command'} refused ({self.code}): {self.message}")


class ConnectionClosed(DrapeError):
    """The connection is closed; ``code`` and ``reason`` are the close frame's (None if none)."""

    def __init__(self, code: Optional[int], reason: str):
        self.code = code
        self.reason = reason
        super().__init__(f"connection closed ({code}{': ' + reason if reason else ''})")


class VersionMismatch(ConnectionClosed):
    """The server speaks another protocol version (close code 4001): do not retry as is."""


@dataclasses.dataclass(frozen=True)
class Topology:
    """A cloth's grid: ``triangles`` (m, 3) vertex indices and ``uvs`` (n, 2), n the vertices a
    frame carries. ``vertices`` (n,) holds the lattice index j nx + i of each vertex of a cut
    cloth (the particle commands name); it is None for a whole lattice, whose vertex k is
    particle k (PROTOCOL.md 4.3)."""

    cloth: int
    nx: int
    ny: int
    triangles: np.ndarray
    uvs: np.ndarray
    vertices: Optional[np.ndarray] = None

    @property
    def vertex_count(self) -> int:
        """Vertices per frame: nx ny, or a cut cloth's present particles."""
        return self.nx * self.ny if self.vertices is None else int(self.vertices.size)

    def particle(self, vertex: int) -> int:
        """The lattice index of a frame's vertex (what pin, grab and release name)."""
        return vertex if self.vertices is None else int(self.vertices[vertex])


def spring(stiffness: Optional[float] = None, damping: Optional[float] = None) -> Dict[str, float]:
    """A spring object: stiffness k in N/m, damping c in N*s/m (omitted members are kept)."""
    return _fields(stiffness=stiffness, damping=damping)


def fabric(
    density: Optional[float] = None,
    stretch_u: Optional[float] = None,
    stretch_v: Optional[float] = None,
    shear: Optional[float] = None,
    bending_u: Optional[float] = None,
    bending_v: Optional[float] = None,
    stretch_damping: Optional[float] = None,
    shear_damping: Optional[float] = None,
    bending_damping: Optional[float] = None,
    relaxation_time: Optional[float] = None,
    buckling: Optional[bool] = None,
) -> Dict[str, Any]:
    """A fabric object in physical units (omitted members are kept): density in kg/m^2;
    stretch_u, stretch_v (warp, weft) and shear in N/m; bending_u, bending_v in N*m;
    stretch_damping and shear_damping in N*s/m; bending_damping in N*m*s (or all three as a
    relaxation_time tau in s: each damping tau times its stiffness); buckling (compressed
    structural springs give way past their cells' buckling load; on by default). Drape maps it
    onto the lattice so that the cloth behaves alike at every resolution (README)."""
    return _fields(
        density=density,
        stretch_u=stretch_u,
        stretch_v=stretch_v,
        shear=shear,
        bending_u=bending_u,
        bending_v=bending_v,
        stretch_damping=stretch_damping,
        shear_damping=shear_damping,
        bending_damping=bending_damping,
        relaxation_time=relaxation_time,
        buckling=buckling,
    )


def disc(radius: float, center: Optional[Sequence[float]] = None) -> Dict[str, Any]:
    """A cloth_shape: the disc of ``radius`` m about ``center`` [s, t] m in the lattice's plane
    (s along u_axis, t along v_axis from particle (0, 0); default: the lattice's middle)."""
    return _fields(type="disc", radius=radius, center=center)


def ellipse(radii: Sequence[float], center: Optional[Sequence[float]] = None) -> Dict[str, Any]:
    """A cloth_shape: the ellipse of semi-axes ``radii`` [along u, along v] m about ``center``."""
    return _fields(type="ellipse", radii=radii, center=center)


def polygon(points: Sequence[Sequence[float]]) -> Dict[str, Any]:
    """A cloth_shape: the simple polygon of corners ``points`` [[s, t], ...] m, in order."""
    return _fields(type="polygon", points=points)


def wind(model: Optional[str] = None, velocity: Optional[Vector] = None, coefficient: Optional[float] = None):
    """A wind object: model ``"none"``, ``"viscous"`` (F = c (u - v) per particle, c in N*s/m)
    or ``"aerodynamic"`` (F = c A ((u - v) . n) n per triangle, c in N*s/m^3); air velocity u in m/s."""
    return _fields(model=model, velocity=velocity, coefficient=coefficient)


def _plain(value: Any) -> Any:
    """numpy arrays and scalars as JSON values."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _fields(**fields: Any) -> Dict[str, Any]:
    """The given fields without those left as None, as JSON values."""
    return {k: _plain(v) for k, v in fields.items() if v is not None}


class Client:
    """One connection to a Drape server. Make it with ``await drape.connect(url)``."""

    def __init__(self, socket, reply_timeout: float):
        self._socket = socket
        self._reply_timeout = reply_timeout
        self._ids = itertools.count(1)
        self._pending: Dict[int, asyncio.Future] = {}
        self._changed = asyncio.Condition()
        self._frame_queues: List[asyncio.Queue] = []
        self._closed: Optional[ConnectionClosed] = None
        #: The hello message (``client`` is this connection's number, ``rate`` the frame rate, 1/s).
        self.hello: Dict[str, Any] = {}
        #: The latest state message (PROTOCOL.md 4.2).
        self.state: Dict[str, Any] = {}
        #: Cloth id -> its grid.
        self.topologies: Dict[int, Topology] = {}
        #: Cloth id -> its newest frame received.
        self.frames: Dict[int, Frame] = {}
        #: The newest frame index received (-1 before the first frame).
        self.frame_index = -1
        #: The latest stats message (None until the first, at most 0.25 s after connecting).
        self.stats: Optional[Dict[str, Any]] = None
        #: Event messages (divergences), oldest first.
        self.events: List[Dict[str, Any]] = []
        #: Error replies to commands sent without an id (``post``), oldest first.
        self.errors: List[Dict[str, Any]] = []
        #: Whether the server is holding back this connection's frames (``lagging`` messages).
        self.lagging = False
        #: Frames ignored because their vertex count did not match the cloth's topology.
        self.ignored_frames = 0
        self._receiver = asyncio.ensure_future(self._receive())

    # -- the connection --------------------------------------------------------------------

    async def close(self) -> None:
        """Closes the connection (code 1000) and waits for the receiver to stop."""
        await self._socket.close()
        await asyncio.gather(self._receiver, return_exceptions=True)

    async def __aenter__(self) -> "Client":
        return self

    async def __aexit__(self, *exc) -> None:
        await self.close()

    @property
    def closed(self) -> Optional[ConnectionClosed]:
        """None while open, else why it closed."""
        return self._closed

    async def _receive(self) -> None:
        try:
            async for message in self._socket:
                if isinstance(message, bytes):
                    self._on_frame(message)
                else:
                    self._on_text(json.loads(message))
                async with self._changed:
                    self._changed.notify_all()
        except websockets.ConnectionClosed:
            pass
        finally:
            code, reason = self._socket.close_code, self._socket.close_reason or ""
            error_type = VersionMismatch if code == CLOSE_VERSION_MISMATCH else ConnectionClosed
            self._closed = error_type(code, reason)
            for future in self._pending.values():
                if not future.done():
                    future.set_exception(self._closed)
            self._pending.clear()
            for queue in self._frame_queues:
                queue.put_nowait(None)
            async with self._changed:
                self._changed.notify_all()

    def _on_text(self, message: Dict[str, Any]) -> None:
        kind = message.get("type")
        if kind == "reply":
            future = self._pending.pop(message.get("id"), None)
            if future is not None and not future.done():
                future.set_result(message)
            elif not message.get("ok", True):
                self.errors.append(message)
        elif kind == "state":
            self.state = message
            listed = {cloth["id"] for cloth in message["cloths"]}
            for gone in set(self.topologies) - listed:  # a removed cloth: drop what we hold of it
                del self.topologies[gone]
            for gone in set(self.frames) - listed:
                del self.frames[gone]
        elif kind == "topology":
            nx, ny = message["nx"], message["ny"]
            vertices = message.get("vertices")
            topology = Topology(
                message["cloth"],
                nx,
                ny,
                np.asarray(message["triangles"], dtype=np.int32).reshape(-1, 3),
                np.asarray(message["uvs"], dtype=np.float64).reshape(-1, 2),
                None if vertices is None else np.asarray(vertices, dtype=np.int64),
            )
            held = self.frames.get(message["cloth"])
            if held is not None and held.vertex_count != topology.vertex_count:
                del self.frames[message["cloth"]]  # a frame of the old grid
            self.topologies[message["cloth"]] = topology
        elif kind == "stats":
            self.stats = message
        elif kind == "event":
            self.events.append(message)
        elif kind == "lagging":
            self.lagging = bool(message["lagging"])
        elif kind == "hello":
            self.hello = message

    def _on_frame(self, data: bytes) -> None:
        try:
            frame = decode_frame(data)
        except FrameError:
            self.ignored_frames += 1
            return
        topology = self.topologies.get(frame.cloth)
        if topology is None or topology.vertex_count != frame.vertex_count:
            self.ignored_frames += 1  # an old grid's frame after a new topology (PROTOCOL.md 3)
            return
        self.frames[frame.cloth] = frame
        self.frame_index = max(self.frame_index, frame.index)
        for queue in self._frame_queues:
            if queue.full():
                queue.get_nowait()  # a slow reader loses the oldest frame, never the newest
            queue.put_nowait(frame)

    # -- waiting for the world ----------------------------------------------------------------

    async def wait_for(self, predicate: Callable[[], Any], timeout: float = 30.0) -> Any:
        """Waits until ``predicate()`` is true after some message, and returns its value.

        Raises asyncio.TimeoutError after ``timeout`` s and ConnectionClosed if the connection
        closes first.
        """

        def ready():
            return predicate() or self._closed

        async with self._changed:
            result = await asyncio.wait_for(self._changed.wait_for(ready), timeout)
        value = predicate()
        if not value:
            raise result
        return value

    async def wait_frame(self, index: int, cloth: Optional[int] = None, timeout: float = 30.0) -> Frame:
        """The first frame whose index is at least ``index``: of ``cloth``, or of any cloth.

        With the ``frame`` of a reply, this is the first frame that shows the command's effect.
        """

        def found():
            frames = [self.frames.get(cloth)] if cloth is not None else list(self.frames.values())
            return next((f for f in frames if f is not None and f.index >= index), None)

        return await self.wait_for(found, timeout)

    async def next_frame(self, cloth: Optional[int] = None, timeout: float = 30.0) -> Frame:
        """The next frame received after this call (of ``cloth``, or of any cloth)."""
        return await self.wait_frame(self.frame_index + 1, cloth, timeout)

    async def next_stats(self, timeout: float = 5.0) -> Dict[str, Any]:
        """The next stats message (sent every 0.25 s)."""
        previous = self.stats
        return await self.wait_for(lambda: self.stats if self.stats is not previous else None, timeout)

    async def iter_frames(self, max_queued: int = 256) -> AsyncIterator[Frame]:
        """Every frame received from now on, in order, until the connection closes.

        At most ``max_queued`` frames wait for a slow consumer; beyond that the oldest are dropped.
        """
        queue: asyncio.Queue = asyncio.Queue(max_queued)
        self._frame_queues.append(queue)
        try:
            while True:
                frame = await queue.get()
                if frame is None:
                    return
                yield frame
        finally:
            self._frame_queues.remove(queue)

    def positions(self, cloth: int) -> np.ndarray:
        """The newest positions of a cloth, (n, 3) in m (KeyError before its first frame)."""
        return self.frames[cloth].positions

    def cloth(self, cloth: int) -> Dict[str, Any]:
        """A cloth's object of the latest state (its description, PROTOCOL.md 4.2)."""
        return next(c for c in self.state["cloths"] if c["id"] == cloth)

    @property
    def cloth_ids(self) -> List[int]:
        """The ids of the cloths of the latest state, increasing."""
        return [c["id"] for c in self.state.get("cloths", [])]

    # -- commands -------------------------------------------------------------------------------

    async def command(self, type: str, **fields: Any) -> Dict[str, Any]:
        """Sends any command (fields left as None are omitted) and returns its reply.

        Raises CommandError if the server refuses it, asyncio.TimeoutError if no reply comes in
        the reply timeout, ConnectionClosed if the connection closes first.
        """
        if self._closed:
            raise self._closed
        command_id = next(self._ids)
        future = asyncio.get_running_loop().create_future()
        self._pending[command_id] = future
        try:
            await self._socket.send(json.dumps({"type": type, "id": command_id, **_fields(**fields)}))
            reply = await asyncio.wait_for(future, self._reply_timeout)
        finally:
            self._pending.pop(command_id, None)
        if not reply["ok"]:
            raise CommandError(reply)
        return reply

    async def post(self, type: str, **fields: Any) -> None:
        """Sends a command without an id: no reply on success; a refusal lands in ``errors``."""
        if self._closed:
            raise self._closed
        await self._socket.send(json.dumps({"type": type, **_fields(**fields)}))

    async def get_state(self) -> Dict[str, Any]:
        """The whole state now (also kept in ``state``); returns the state object."""
        return (await self.command("get_state"))["state"]

    async def set_params(
        self,
        cloth: Optional[int] = None,
        *,
        fabric: Optional[Dict[str, float]] = None,
        structural: Optional[Dict[str, float]] = None,
        shear: Optional[Dict[str, float]] = None,
        flex: Optional[Dict[str, float]] = None,
        particle_mass: Optional[float] = None,
        gravity: Optional[Vector] = None,
        damping: Optional[float] = None,
        wind: Optional[Dict[str, Any]] = None,
        thickness: Optional[float] = None,
        self_collision: Optional[bool] = None,
    ):
        """Changes forces of one cloth (or all, with ``cloth`` None), keeping its motion.

        fabric: ``fabric(...)``, the cloth in physical units (it replaces the springs; explicit
        structural, shear or flex given with it override its springs of that type);
        structural, shear, flex: ``spring(stiffness N/m, damping N*s/m)``; particle_mass, kg;
        gravity, m/s^2; damping, global N*s/m; wind: ``wind(model, velocity m/s, coefficient)``;
        thickness: contact thickness, m (at most half the lattice spacing); self_collision: contact
        of the cloth with itself.
        """
        return await self.command(
            "set_params",
            cloth=cloth,
            fabric=fabric,
            structural=structural,
            shear=shear,
            flex=flex,
            particle_mass=particle_mass,
            gravity=gravity,
            damping=damping,
            wind=wind,
            thickness=thickness,
            self_collision=self_collision,
        )

    async def set_material(self, preset: str, cloth: Optional[int] = None):
        """Applies a material preset (canvas, silk, knit, rubber) to one cloth or all."""
        return await self.command("set_material", preset=preset, cloth=cloth)

    async def add_cloth(self, **cloth: Any) -> int:
        """Adds a cloth at rest in its flat shape; returns its id.

        Fields (all optional, PROTOCOL.md's ``cloth`` object): name; width, height (m); nx, ny
        (particles); particles_per_metre; origin (m), u_axis, v_axis; areal_density (kg/m^2);
        material; fabric (``fabric``, physical units); shape (``disc``, ``ellipse``, ``polygon``:
        the outline the cloth is cut to); pins (none, top_corners, top_edge, nail); edge_pins (a list of ``edge_pin``:
        edge, angular_velocity in rad/s, angle in rad: edges held still or turning); structural,
        shear, flex (``spring``); particle_mass (kg); gravity (m/s^2); damping (N*s/m); wind
        (``wind``); thickness (m) and self_collision for contact.
        """
        return (await self.command("add_cloth", **cloth))["cloth"]

    async def reset(self, cloth: Optional[int] = None, **changes: Any):
        """Rebuilds one cloth (or all) at rest in its flat shape, after applying the given fields
        of the ``cloth`` object (see add_cloth) to its description."""
        return await self.command("reset", cloth=cloth, **changes)

    async def remove_cloth(self, cloth: int):
        """Removes a cloth."""
        return await self.command("remove_cloth", cloth=cloth)

    async def pause(self):
        """Stops the simulation clock (and a running step)."""
        return await self.command("pause")

    async def resume(self):
        """Restarts the simulation clock."""
        return await self.command("resume")

    async def step(self, frames: int = 1, wait: bool = False):
        """Advances ``frames`` frames at the frame rate, then pauses; the reply's ``last_frame``
        is the index of the last one. With ``wait``, returns once the step has ended: the state
        that says so has arrived (``steps_left`` 0), after the last frame, or earlier if a
        divergence or another client's pause or resume cut it short."""
        reply = await self.command("step", frames=frames)
        if wait:

            def ended():
                return self.state["steps_left"] == 0 and self.state["frame"] >= reply["frame"]

            await self.wait_for(ended, 10.0 + 2.0 * frames / self.hello.get("rate", 60.0))
        return reply

    async def set_integrator(
        self,
        method: Optional[str] = None,
        *,
        dt: Optional[float] = None,
        auto_dt: Optional[bool] = None,
        substeps: Optional[Any] = None,
        safety: Optional[float] = None,
        tolerance: Optional[float] = None,
        max_substeps: Optional[int] = None,
        newton_tolerance: Optional[float] = None,
        newton_iterations: Optional[int] = None,
        newton_must_converge: Optional[bool] = None,
        linear_solver: Optional[str] = None,
        cg_tolerance: Optional[float] = None,
    ):
        """Changes the time stepping of the whole world (omitted fields are kept).

        method: explicit_euler, symplectic_euler, velocity_verlet, rk4, dopri5, or the implicit
        backward_euler, bdf2, implicit_midpoint; dt: largest step, s; auto_dt: cap steps at
        safety * stable_dt (the implicit methods have no cap); substeps: steps per frame or
        ``"auto"``; tolerance: dopri5's error per step, m; max_substeps: cap on steps per frame;
        newton_tolerance: the implicit methods' Newton iteration stops when no particle's
        position defect, or update, is larger, m;
        newton_iterations: their Newton iterations before a step is retried in halves;
        newton_must_converge: False takes the iterate after newton_iterations as it is, never
        retrying (with 1 iteration: the linearised step of production cloth solvers);
        linear_solver: ``"cholesky"`` (exact) or ``"cg"`` (conjugate gradients stopped at
        cg_tolerance, a relative residual).
        """
        return await self.command(
            "set_integrator",
            method=method,
            dt=dt,
            auto_dt=auto_dt,
            substeps=substeps,
            safety=safety,
            tolerance=tolerance,
            max_substeps=max_substeps,
            newton_tolerance=newton_tolerance,
            newton_iterations=newton_iterations,
            newton_must_converge=newton_must_converge,
            linear_solver=linear_solver,
            cg_tolerance=cg_tolerance,
        )

    async def set_cloth_contact(
        self,
        enabled: Optional[bool] = None,
        *,
        static_friction: Optional[float] = None,
        kinetic_friction: Optional[float] = None,
    ):
        """Changes contact between cloths (omitted fields are kept).

        enabled: contact between different cloths; static_friction >= kinetic_friction >= 0: the
        Coulomb friction between touching layers.
        """
        return await self.command(
            "set_cloth_contact", enabled=enabled, static_friction=static_friction, kinetic_friction=kinetic_friction
        )

    async def add_obstacle(self, shape: str, **fields: Any) -> int:
        """Adds a sphere, box or plane; returns its id.

        Fields (PROTOCOL.md's ``obstacle`` object): center (m), velocity (m/s), angular_velocity
        (rad/s, its spin about its centre), radius (m), half_extents (m), orientation
        [x, y, z, w], normal, static_friction, kinetic_friction, restitution, relaxation.
        """
        return (await self.command("add_obstacle", shape=shape, **fields))["obstacle"]

    async def update_obstacle(self, obstacle: int, **fields: Any):
        """Changes the given fields of an obstacle (those of add_obstacle, shape included)."""
        return await self.command("update_obstacle", obstacle=obstacle, **fields)

    async def remove_obstacle(self, obstacle: int):
        """Removes an obstacle."""
        return await self.command("remove_obstacle", obstacle=obstacle)

    async def pin(
        self,
        cloth: int,
        particle: Optional[int] = None,
        *,
        i: Optional[int] = None,
        j: Optional[int] = None,
        position: Optional[Vector] = None,
        velocity: Optional[Vector] = None,
        preset: Optional[str] = None,
    ):
        """Pins a particle (by index j nx + i, or by i and j) at ``position`` (m, default where it
        is) moving at ``velocity`` (m/s); or, with ``preset``, replaces every pin with a layout."""
        return await self.command(
            "pin", cloth=cloth, particle=particle, i=i, j=j, position=position, velocity=velocity, preset=preset
        )

    async def unpin(self, cloth: int, particle: Optional[int] = None, *, i=None, j=None, all: Optional[bool] = None):
        """Frees a pinned or grabbed particle, or every particle with ``all=True``."""
        return await self.command("unpin", cloth=cloth, particle=particle, i=i, j=j, all=all)

    async def grab(self, cloth: int, particle: Optional[int] = None, *, target: Vector, i=None, j=None):
        """Drags a particle towards ``target`` (m); send again to move the target."""
        return await self.command("grab", cloth=cloth, particle=particle, i=i, j=j, target=target)

    async def release(self, cloth: int, particle: Optional[int] = None, *, i=None, j=None):
        """Lets go of a grabbed particle; it keeps the velocity it was dragged at."""
        return await self.command("release", cloth=cloth, particle=particle, i=i, j=j)

    async def subscribe(self, rate: Optional[float] = None, encoding: Optional[str] = None, frames=None):
        """Sets this connection's stream: ``rate`` frames/s at most, ``encoding`` f32 or q16,
        ``frames`` False for JSON messages only. Returns the reply (the settings now)."""
        return await self.command("subscribe", rate=rate, encoding=encoding, frames=frames)

    async def load_scene(self, name: Optional[str] = None, scene: Optional[Dict[str, Any]] = None):
        """Replaces the world with a scene of the server's directory (``name``) or an inline
        ``scene`` object. The reply carries the scene's name as ``scene``; its ``frame`` is the
        first frame of the new world (``frames`` may still hold the old world's last frames of
        cloth ids that exist in both). The new state and topologies arrive before the reply."""
        return await self.command("load_scene", name=name, scene=scene)

    async def snapshot(self, name: Optional[str] = None):
        """Saves the whole world under ``name`` (default "default")."""
        return await self.command("snapshot", name=name)

    async def restore(self, name: Optional[str] = None):
        """Puts the world back to a snapshot; the run then continues bit for bit as from it."""
        return await self.command("restore", name=name)


class connect:
    """Opens a connection: ``client = await connect(url)`` or ``async with connect(url) as client``.

    Offers subprotocol drape.1 and checks the server's hello; returns once the hello, the state
    and every cloth's topology have arrived. ``rate``, ``encoding`` and ``frames`` are passed to
    ``subscribe`` if given. Raises VersionMismatch if the server speaks another version.
    """

    def __init__(
        self,
        url: str = "ws://127.0.0.1:8080/ws",
        *,
        rate: Optional[float] = None,
        encoding: Optional[str] = None,
        frames: Optional[bool] = None,
        open_timeout: float = 10.0,
        reply_timeout: float = 30.0,
    ):
        self._args = (url, rate, encoding, frames, open_timeout, reply_timeout)
        self._client: Optional[Client] = None

    def __await__(self):
        return self._open().__await__()

    async def __aenter__(self) -> Client:
        self._client = await self._open()
        return self._client

    async def __aexit__(self, *exc) -> None:
        await self._client.close()

    async def _open(self) -> Client:
        url, rate, encoding, frames, open_timeout, reply_timeout = self._args
        socket = await websockets.connect(
            url, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=open_timeout, compression=None
        )
        client = Client(socket, reply_timeout)
        try:

            def greeted():
                topologies_in = all(c["id"] in client.topologies for c in client.state.get("cloths", []))
                return bool(client.hello and client.state and topologies_in)

            await client.wait_for(greeted, open_timeout)
            if socket.subprotocol != SUBPROTOCOL or client.hello.get("version") != VERSION:
                raise VersionMismatch(None, f"the server does not speak {SUBPROTOCOL}: {client.hello}")
            if rate is not None or encoding is not None or frames is not None:
                await client.subscribe(rate=rate, encoding=encoding, frames=frames)
        except BaseException:
            await client.close()
            raise
        return client
