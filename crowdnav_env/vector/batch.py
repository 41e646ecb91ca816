"""The worlds of a vector env packed into padded arrays for the many-world kernels.

Each scenario's goal, radii and static segments go into per-env slots, and the crowd's
frames into one (envs, frames, people, 2) array, so one kernel call reads every env's world.

The crowds are advanced in batch too. When people ignore the robot (the default), each env's
crowd state (positions, velocities, headings, waypoints, ...) lives in padded arrays, its
chipmunk space writes its batch records into this batch's memory, and one compiled call
(:func:`~crowdnav_env.vector.kernels.advance_many`) simulates the missing frames of every
env that needs them, straight into the packed frames: the same kernel and C calls, frame by
frame, as a single env's :class:`~crowdnav_env.sim.tape.CrowdTape` makes, so the crowd is
the same bit for bit. With ``robot_visible=True`` people react to the robot: each env keeps
its simulator and recorded tape and is stepped one frame a step.

The open families (``circle_crossing``, ``square_crossing``), the corridor, the room and the
mixed family of them are reset in batch as well: :meth:`WorldBatch.load_batched` makes every
resetting env's scenario, world arrays and chipmunk space in one compiled call
(:func:`~crowdnav_env.vector.kernels.load_open_many`, ``load_room_many``,
``load_mixed_many``), and an env's :class:`Scenario` object is only made (from its seed)
when asked for.
"""

from __future__ import annotations

import weakref
from typing import Any, NoReturn

import numpy as np

from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.env import new_crowd
from crowdnav_env.scenarios import Scenario, ScenarioGenerationError, make_scenario, room_kernels
from crowdnav_env.scenarios.base import _family_key
from crowdnav_env.scenarios.mixed import MIXED_FAMILIES
from crowdnav_env.scenarios.open_kernels import OPEN_FAMILIES, open_family_arguments
from crowdnav_env.scenarios.room import failure, room_arguments
from crowdnav_env.sim import chipmunk, chipmunk_kernels
from crowdnav_env.sim.chipmunk import CrowdSpace
from crowdnav_env.sim.crowd import (
    CROWD_ITERATIONS,
    CrowdSimulator,
    SocialForceParams,
    crowd_start,
    kernel_constants,
)
from crowdnav_env.sim.tape import CrowdTape
from crowdnav_env.sim.world import CrowdWorld
from crowdnav_env.vector import kernels

#: Padded arrays and their shapes past the env axis: "H" people, "W" waypoints a person,
#: "S" static segments, "E" obstacle edges, "R" batch-record rows, "F" frames; ints fixed.
_LAYOUT: dict[str, tuple[tuple[str | int, ...], type]] = {
    "human_r": (("H",), np.float64),
    "tape_pos": (("F", "H", 2), np.float64),
    "tape_vel": (("F", "H", 2), np.float64),
    "seg_a": (("S", 2), np.float64),
    "seg_b": (("S", 2), np.float64),
    "crowd_pos": (("H", 2), np.float64),
    "crowd_vel": (("H", 2), np.float64),
    "crowd_head": (("H",), np.float64),
    "waypoints": (("H", "W", 2), np.float64),
    "waypoint_index": (("H",), np.int64),
    "speeds": (("H",), np.float64),
    "stopped": (("H",), np.bool_),
    "speed_cap": (("H",), np.float64),
    "edge_a": (("E", 2), np.float64),
    "edge_b": (("E", 2), np.float64),
    "record_rows": (("H",), np.int64),
    "records": (("R", 4), np.float64),
}


class WorldBatch:
    """Padded per-env world arrays (see the module doc).

    :param num_envs: number of envs.
    :param config: the envs' options (all envs share them).
    :param horizon: episode length in steps (frames 0..horizon are packed).
    """

    def __init__(self, num_envs: int, config: CrowdNavConfig, horizon: int) -> None:
        n = int(num_envs)
        self.config = config
        self.horizon = int(horizon)
        self.frames = self.horizon + 1
        self.chunk = int(config.tape_chunk)
        #: People react to the robot: per-env simulators and recorded tapes (module doc).
        self.recorded = bool(config.robot_visible)
        #: Each env's scenario; None until :meth:`scenario` makes a ``load_open`` env's.
        self.scenarios: list[Scenario | None] = [None] * n
        self.simulators: list[CrowdSimulator | None] = [None] * n
        self.tapes: list[CrowdTape | None] = [None] * n
        self._worlds: list[CrowdWorld | None] = [None] * n
        self._sizes: dict[str | int, int] = {"H": 0, "W": 0, "S": 0, "E": 0, "R": 0}
        self._sizes["F"] = self.frames
        #: (N, 2) robot goals; (N,) robot radii, people, static segments, obstacle edges,
        #: waypoints a person, frames copied or simulated so far.
        self.goals = np.zeros((n, 2))
        self.robot_r = np.zeros(n)
        self.n_humans = np.zeros(n, dtype=np.int64)
        self.n_segments = np.zeros(n, dtype=np.int64)
        self.n_edges = np.zeros(n, dtype=np.int64)
        self.n_waypoints = np.zeros(n, dtype=np.int64)
        self.filled = np.zeros(n, dtype=np.int64)
        #: (N,) whether people walk on through their waypoints; chipmunk space and batch
        #: struct addresses; (N, BLOCK_WORDS) the batch structs.
        self.cycle = np.zeros(n, dtype=np.bool_)
        self.space = np.zeros(n, dtype=np.int64)
        self.data = np.zeros(n, dtype=np.int64)
        self.blocks = np.zeros((n, chipmunk.BLOCK_WORDS), dtype=np.int64)
        self._params = SocialForceParams()
        self.constants = kernel_constants(self._params, config.dt)
        self.substeps = self._params.substeps
        #: Each env's chipmunk space (people ignoring the robot).
        self.spaces: list[CrowdSpace | None] = [None] * n
        # The padded arrays of _LAYOUT (declared for type checkers).
        self.human_r = self.tape_pos = self.tape_vel = self.seg_a = self.seg_b = np.zeros(0)
        self.crowd_pos = self.crowd_vel = self.crowd_head = self.waypoints = np.zeros(0)
        self.waypoint_index = self.speeds = self.stopped = self.speed_cap = np.zeros(0)
        self.edge_a = self.edge_b = self.record_rows = self.records = np.zeros(0)
        for name, (dims, dtype) in _LAYOUT.items():
            setattr(self, name, np.zeros((n, *(self._size(d) for d in dims)), dtype=dtype))
        #: People ignore the robot in an open family, the corridor, the room or a mix of
        #: them: resets in batch (module doc). The batched spaces add their discs in
        #: compiled code, so only where that ABI holds (``chipmunk.NATIVE_DISCS``; elsewhere
        #: each env is loaded as by :meth:`load`).
        families = [config.scenario]
        if config.scenario == "mixed":
            families = list(dict(config.scenario_options).get("families", MIXED_FAMILIES))
        self.batched = (
            not self.recorded
            and all(f in OPEN_FAMILIES or f == "room" for f in families)
            and chipmunk.NATIVE_DISCS
        )
        self._seeds = np.zeros(n, dtype=np.int64)  # the scenario seeds of load_batched's envs
        self._lazy = np.zeros(n, dtype=np.bool_)  # env's Scenario not made yet (load_batched)
        self._batch_arrays: tuple[tuple[Any, ...], ...] | None = None
        #: Counts the padded arrays' growths (cached argument tuples check it).
        self.layout_version = 0
        if self.batched:
            self._init_batched(n)

    def _init_batched(self, n: int) -> None:
        c, p = self.config, self.config.human_params
        h = int(p.n_humans)
        self._people: tuple[Any, ...]
        self._walls = np.zeros((4, 4, 2))
        if c.scenario == "mixed":
            self._init_mixed(h, dict(c.scenario_options))
            boxes, sizes = self._mixed_boxes, {"W": self._mixed_waypoints}
        elif c.scenario == "room":
            key, room = self._room_people(h, dict(c.scenario_options))
            self._people = (key, *room)
            boxes, sizes = 4 + room[1][1][1], {"W": room_kernels.N_WAYPOINTS}
        else:
            kind, key, size, arena, separate = open_family_arguments(
                c.scenario, p, dict(c.scenario_options)
            )
            self._people = (kind, key, *self._open_people(size, arena, separate, c.scenario))
            boxes, sizes = (2 if c.scenario == "corridor" else 0), {"W": 2}
        self._shapes_of = boxes + h
        sizes.update(S=4 * boxes + 4, E=4 * boxes)
        self.robot_starts = np.zeros((n, 2))  # load_batched's robot starts, row by row
        self._drawn = np.zeros(n, dtype=np.int64)  # the mixed family's drawn families
        # the spaces load_batched builds are this batch's: their bodies' and shapes' addresses
        self._ids = np.zeros((n, chipmunk.record_rows(h)), dtype=np.uintp)
        self._bodies = np.zeros((n, h + 1), dtype=np.int64)
        self._shapes = np.zeros((n, self._shapes_of), dtype=np.int64)
        self._n_shapes = np.zeros(n, dtype=np.int64)
        self._owned = np.zeros(n, dtype=np.bool_)
        self._fit(H=h, R=chipmunk.record_rows(h), **sizes)
        self._calls = (
            CROWD_ITERATIONS,
            chipmunk.CONTACT_SOLVER or 0,
            chipmunk.SPACE_CALLS,
            np.array(chipmunk.DISC_CALLS, dtype=np.int64),
            np.array(chipmunk.FREE_CALLS, dtype=np.int64),
            chipmunk.BLOCK_LAYOUT,
            chipmunk.FIELDS,
            chipmunk.BODY_ID_FIELD,
            chipmunk.EACH_BODY,
            chipmunk.GET_BODIES,
            chipmunk.BOX_CALLS,
        )
        weakref.finalize(
            self, _free_owned, self.space, self._shapes, self._n_shapes, self._bodies,
            self.n_humans, self._owned,
        )  # fmt: skip

    def _cycle(self, family: str) -> bool:
        """Whether ``family``'s people walk on through their waypoints (its on_goal)."""
        default = "new_goal" if family in ("room", "corridor") else "stop"
        return (self.config.human_params.on_goal or default) == "new_goal"

    def _open_people(
        self, size: float, arena: float, separate: bool, family: str
    ) -> tuple[Any, ...]:
        """``kernels._open_row``'s people of ``family`` (its layout size, arena option and
        goal rule)."""
        p = self.config.human_params
        return (
            bool(p.randomize_attributes),
            float(p.human_radius),
            float(p.human_speed),
            float(p.robot_radius),
            size,
            arena,
            separate,
            int(p.n_humans),
            self._cycle(family),
        )

    def _room_people(self, h: int, options: dict[str, Any]) -> tuple[int, tuple[Any, ...]]:
        """The room's family key and ``kernels._room_row``'s ``room`` (its walls kept)."""
        key, attributes, room_options, walls = room_arguments(self.config.human_params, options)
        self._walls = walls
        return key, (attributes, room_options, h, self._cycle("room"))

    def _init_mixed(self, h: int, options: dict[str, Any]) -> None:
        """The mixed family's arguments: per listed family its kind and numbers (the
        families' default options, as ``mixed`` makes them)."""
        p = self.config.human_params
        self._families = tuple(options.get("families", MIXED_FAMILIES))
        rows = []
        for family in self._families:
            if family == "room":
                rows.append((kernels.ROOM, 0.0, 0.0, False, self._cycle(family)))
            else:
                kind, _, size, arena, separate = open_family_arguments(family, p, {})
                rows.append((kind, size, arena, separate, self._cycle(family)))
        kinds, sizes, arenas, separates, cycles = zip(*rows, strict=True)
        self._mixed = (
            np.array(kinds, dtype=np.int64),
            np.array(sizes),
            np.array(arenas),
            np.array(separates, dtype=np.bool_),
            np.array(cycles, dtype=np.bool_),
        )
        _, self._room = self._room_people(h, {})
        self._people = (
            _family_key("mixed"),
            bool(p.randomize_attributes),
            float(p.human_radius),
            float(p.human_speed),
            float(p.robot_radius),
            h,
        )
        room = "room" in self._families
        self._mixed_boxes = 4 + self._room[1][1][1] if room else 2 * ("corridor" in self._families)
        self._mixed_waypoints = room_kernels.N_WAYPOINTS if room else 2

    def _no_copies(self, *_: object) -> NoReturn:
        raise TypeError(
            "a vector env's world batch cannot be copied or pickled: its crowds live in "
            "chipmunk spaces that it frees itself (a copy would step freed memory); make a "
            "new vector env with the same options and seeds instead"
        )

    __copy__ = __deepcopy__ = __reduce_ex__ = _no_copies

    def _size(self, dim: str | int) -> int:
        return dim if isinstance(dim, int) else self._sizes[dim]

    def load(self, env: int, scenario: Scenario) -> None:
        """Start env ``env``'s episode in ``scenario``: a new crowd at frame 0."""
        h = scenario.n_humans
        smap = scenario.static_map
        s = len(smap.seg_a)
        w = scenario.human_waypoints.shape[1]
        self._fit(H=h, W=w, S=s, E=len(smap.edge_a), R=chipmunk.record_rows(h))
        self._release(env)
        self.scenarios[env] = scenario
        self._lazy[env] = False
        self._worlds[env] = None
        self.goals[env] = scenario.robot_goal
        self.robot_r[env] = scenario.robot_radius
        self.n_humans[env] = h
        self.human_r[env, :h] = scenario.human_radii
        self.n_segments[env] = s
        self.seg_a[env, :s] = smap.seg_a
        self.seg_b[env, :s] = smap.seg_b
        self.filled[env] = 0
        if self.recorded:
            sim, tape = new_crowd(scenario, self.config)
            self.simulators[env], self.tapes[env] = sim, tape
            self._copy_frames(env)
            return
        # The state a CrowdSimulator starts from, straight into the padded arrays.
        start = crowd_start(scenario, self._params)
        edge_a, edge_b = smap.edge_a, smap.edge_b
        e = len(edge_a)
        self.n_edges[env] = e
        self.edge_a[env, :e], self.edge_b[env, :e] = edge_a, edge_b
        self.crowd_pos[env, :h] = self.tape_pos[env, 0, :h] = start.position
        self.crowd_vel[env, :h] = self.tape_vel[env, 0, :h] = start.velocity
        self.crowd_head[env, :h] = start.heading
        self.n_waypoints[env] = w
        self.waypoints[env, :h, :w] = scenario.human_waypoints
        self.waypoint_index[env, :h] = start.waypoint_index
        self.speeds[env, :h] = scenario.human_speeds
        self.stopped[env, :h] = start.stopped
        self.speed_cap[env, :h] = start.speed_cap
        self.cycle[env] = start.cycle
        space = CrowdSpace(
            scenario.obstacles,
            start.position,
            np.asarray(scenario.human_radii),
            CROWD_ITERATIONS,
            self.records[env],
            self.blocks[env],
        )
        self.spaces[env] = space
        self.record_rows[env, :h] = space.rows
        self.space[env], self.data[env] = space.space, space.data
        self.filled[env] = 1

    def load_batched(self, rows: np.ndarray, seeds: np.ndarray) -> tuple[np.ndarray, list[str]]:
        """Start the episodes of envs ``rows`` (int64) of an open family, the corridor, the
        room or the mixed family in scenarios ``seeds`` (int64, one per row) in one compiled
        call; the same world as :meth:`load` of each seed's scenario. Returns the robot's
        starts (len(rows), 2), a view valid until the next call, and each row's family.
        ``ScenarioGenerationError`` (as the family raises it) when a scenario cannot be
        made: the envs before it are loaded, it and the ones after it are not."""
        listed = rows.tolist()
        for env in listed:
            if self.spaces[env] is not None:  # built by load: freed by its own finaliser
                self.spaces[env] = None
        if self._batch_arrays is None:  # (re)made after the padded arrays grow
            self._batch_arrays = self._batch_tuples()
        world, crowd, chip = self._batch_arrays
        starts = self.robot_starts[: len(rows)]
        family = self.config.scenario
        outcome = -1
        if family == "mixed":
            drawn = self._drawn[: len(rows)]
            loaded, outcome, placed = kernels.load_mixed_many(
                rows, seeds, self._people, self._mixed, self._room, self._walls, world, crowd,
                chip, self._calls, starts, drawn,
            )  # fmt: skip
            families = [self._families[k] for k in drawn[: min(loaded + 1, len(rows))].tolist()]
        elif family == "room":
            loaded, outcome, placed = kernels.load_room_many(
                rows, seeds, self._people, self._walls, world, crowd, chip, self._calls, starts
            )
            families = [family] * len(rows)
        else:
            loaded, placed = kernels.load_open_many(
                rows, seeds, self._people, world, crowd, chip, self._calls, starts
            )
            families = [family] * len(rows)
        for env in listed[:loaded]:
            self.scenarios[env] = None
            self._worlds[env] = None
        if loaded < len(rows):
            raise ScenarioGenerationError(self._failure(families[loaded], outcome, placed))
        return starts, families

    def _failure(self, family: str, outcome: int, placed: int) -> str:
        """Why a batched scenario of ``family`` could not be made (the family's message)."""
        h = int(self.config.human_params.n_humans)
        if family == "room":
            attributes = self._room[0] if self.config.scenario == "mixed" else self._people[1]
            return failure(outcome, h, attributes[4], placed)
        return (
            f"could not place {h} people in {family} without overlaps "
            f"(placed {placed}); use fewer people or a larger space"
        )

    def _batch_tuples(self) -> tuple[tuple[Any, ...], ...]:
        """The arrays :meth:`load_batched`'s kernels write, grouped (and the crowd's speed
        factor)."""
        world = (
            self.goals,
            self.robot_r,
            self.n_humans,
            self.human_r,
            self.n_segments,
            self.seg_a,
            self.seg_b,
            self.n_edges,
            self.edge_a,
            self.edge_b,
            self.n_waypoints,
        )
        crowd = (
            self.tape_pos,
            self.tape_vel,
            self.crowd_pos,
            self.crowd_vel,
            self.crowd_head,
            self.waypoints,
            self.waypoint_index,
            self.speeds,
            self.stopped,
            self.speed_cap,
            self.filled,
            float(self._params.max_speed_factor),
        )
        chip = (
            self.records,
            self.record_rows,
            self._ids,
            self.blocks,
            self.space,
            self.data,
            self._bodies,
            self._shapes,
            self._owned,
            self._n_shapes,
            self._seeds,
            self._lazy,
            self.cycle,
        )
        return world, crowd, chip

    def scenario(self, env: int) -> Scenario:
        """Env ``env``'s scenario (made from its seed on first use after :meth:`load_batched`)."""
        scenario = self.scenarios[env]
        if scenario is None:
            if not self._lazy[env]:
                raise RuntimeError(f"env {env} has not been reset")
            c = self.config
            scenario = make_scenario(
                c.scenario, int(self._seeds[env]), c.human_params, c.scenario_options
            )
            self.scenarios[env] = scenario
        return scenario

    def _release(self, env: int) -> None:
        """Free env ``env``'s space if :meth:`load_batched` built it (before :meth:`load`)."""
        if self.batched and self._owned[env]:
            h = int(self.n_humans[env])
            chipmunk_kernels.free_space(
                int(self.space[env]),
                self._shapes[env, : self._n_shapes[env]],
                self._bodies[env, : h + 1],
                *chipmunk.FREE_CALLS,
            )
            self._owned[env] = False

    def world(self, env: int) -> CrowdWorld[CrowdTape]:
        """Env ``env``'s :class:`CrowdWorld` (built on first use: the vector env's own steps
        do not need it). Its tape is its own (a recorded crowd's, or simulated afresh from
        the scenario: the same frames as the packed ones)."""
        world = self._worlds[env]
        if world is None:
            scenario = self.scenario(env)
            tape = self.tapes[env] if self.recorded else new_crowd(scenario, self.config)[1]
            assert tape is not None
            world = CrowdWorld(scenario, tape, self.config, self.horizon)
            self._worlds[env] = world
        return world

    def ensure(self, rows: np.ndarray, frame: np.ndarray) -> None:
        """Make frames ``0..frame[j]`` of env ``rows[j]`` available in the packed tape,
        simulating the crowds that lack them in whole chunks, all in one compiled call."""
        short = self.filled[rows] <= frame
        if not short.any():
            return
        envs, last = rows[short], np.minimum(frame[short], self.horizon)
        if self.recorded:
            raise IndexError(
                f"frames {last.tolist()} of envs {envs.tolist()} are not recorded yet "
                "(robot_visible=True: people react to the robot)"
            )
        # As CrowdTape.ensure: up to the end of the chunk holding the last frame.
        stops = np.minimum(1 + self.chunk * -(-last // self.chunk), self.frames)
        kernels.advance_many(
            envs,
            self.filled[envs],
            stops,
            self.tape_pos,
            self.tape_vel,
            self.crowd_pos,
            self.crowd_vel,
            self.crowd_head,
            self.waypoints,
            self.n_waypoints,
            self.waypoint_index,
            self.speeds,
            self.stopped,
            self.speed_cap,
            self.human_r,
            self.n_humans,
            self.edge_a,
            self.edge_b,
            self.n_edges,
            self.cycle,
            self.constants,
            self.substeps,
            self.records,
            self.record_rows,
            self.blocks.view(np.int32),
            chipmunk.COUNTER_INDEX,
            self.space,
            self.data,
            chipmunk.SET_BODIES,
            chipmunk.GET_BODIES,
            chipmunk.EACH_BODY,
            chipmunk.SPACE_STEP,
        )
        self.filled[envs] = stops

    def record(self, rows: np.ndarray, robot_positions: np.ndarray) -> None:
        """Robot-visible crowds: step env ``rows[j]``'s people one frame, reacting to the
        robot at ``robot_positions[j]``, and record the frame."""
        for j, env in enumerate(rows.tolist()):
            sim, tape = self.simulators[env], self.tapes[env]
            assert sim is not None and tape is not None
            frame = sim.step(robot_position=robot_positions[j], robot_radius=self.robot_r[env])
            tape.append(*frame)
            self._copy_frames(env)

    def _copy_frames(self, env: int) -> None:
        tape = self.tapes[env]
        assert tape is not None
        start, stop = int(self.filled[env]), min(tape.length, self.frames)
        if stop > start:
            h = int(self.n_humans[env])
            self.tape_pos[env, start:stop, :h] = tape.positions[start:stop]
            self.tape_vel[env, start:stop, :h] = tape.velocities[start:stop]
            self.filled[env] = stop

    def _fit(self, **sizes: int) -> None:
        """Grow the padded arrays whose dimensions are smaller than ``sizes``."""
        grown = {d: v for d, v in sizes.items() if v > self._sizes[d]}
        if not grown:
            return
        self._sizes.update(grown)
        self._batch_arrays = None
        self.layout_version += 1
        for name, (dims, dtype) in _LAYOUT.items():
            if not grown.keys() & set(dims):
                continue
            old = getattr(self, name)
            new: np.ndarray = np.zeros((len(old), *(self._size(d) for d in dims)), dtype=dtype)
            new[tuple(slice(0, k) for k in old.shape)] = old
            setattr(self, name, new)
        if "R" in grown:  # the live spaces write their records into the moved rows
            for env, space in enumerate(self.spaces):
                if space is not None:
                    space.attach(self.records[env], self.blocks[env])
                    self.data[env] = space.data
            for env in np.flatnonzero(self._owned).tolist() if self.batched else []:
                self.data[env] = chipmunk_kernels.point_block(
                    self.blocks[env],
                    self.records[env],
                    self._ids[env],
                    chipmunk.BLOCK_LAYOUT,
                    chipmunk.FIELDS,
                )


def _free_owned(
    space: np.ndarray,
    shapes: np.ndarray,
    n_shapes: np.ndarray,
    bodies: np.ndarray,
    n_humans: np.ndarray,
    owned: np.ndarray,
) -> None:
    """Free the spaces a batch's :meth:`WorldBatch.load_batched` built (its finaliser)."""
    for env in np.flatnonzero(owned).tolist():
        chipmunk_kernels.free_space(
            int(space[env]),
            shapes[env, : n_shapes[env]],
            bodies[env, : n_humans[env] + 1],
            *chipmunk.FREE_CALLS,
        )
    owned[:] = False
