"""Traffic: road users moving along paths, simulated frame by frame.

Every road user follows a straight :class:`Path` in the world frame W (a lane, a
cyclist strip, a sidewalk band or a zebra crossing) and keeps a safe gap to the one
ahead on the same path. At an intersection, vehicles and cyclists obey a signal
(:data:`SIGNAL_CYCLE_S`) and never enter the junction while cross traffic is in it; on
a straight road they wait at the stop line while pedestrians use the zebra crossing. A vehicle may also be *held* (parked) for a
number of frames. The simulation is deterministic for a given seed; each road user
has a persistent track id for as long as it is in the world.

Time advances in equal steps of at most ``max_step_s`` (1 s): frames
``frame_interval_s`` apart are ``substeps`` steps apart, so frames 30 s apart sample the
same traffic as 1 s frames would, every 30th one (spread over several signal cycles, as
frames sampled from hours of video are), instead of moving road users in 30 s jumps.
Holds and the signal are counted in steps.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sgv3d_data.synth.actors import ActorSpec, draw_actor, draw_vehicle
from sgv3d_data.synth.layout import Layout

#: Road users exist from this far (m) before each road's origin to this far after it.
TRAFFIC_REACH_M = 120.0
_GAP_M = {"vehicle": 2.5, "cyclist": 2.0, "walker": 0.6, "crosser": 0.6}
_STRIDE_M = {"pedestrian": 1.5, "cyclist": 2.2}
#: Gait / pedalling phases are multiples of 2 pi / GAIT_POSES (so their meshes can be reused).
GAIT_POSES = 16
#: Intersection signal cycle (s): the main road (road 0) has green in [0, 20), the minor
#: road in [26, 36); the rest is all-red so the junction clears.
SIGNAL_CYCLE_S = 42.0
_GREEN_S = ((0.0, 20.0), (26.0, 36.0))
#: Arrival rates on the minor road of an intersection, relative to the main road.
_MINOR_ROAD_SHARE = 0.6


@dataclass(frozen=True)
class Path:
    """A straight path in W: points ``start + s * (cos heading, sin heading)`` for s in [0, length].

    Attributes:
        kind: ``vehicle`` (a lane), ``cyclist`` (curb strip), ``walker`` (sidewalk band) or ``crosser`` (zebra).
        road: index of the road it belongs to (for crossers: the road crossed).
        junction: (s0, s1) part of the path inside the intersection, or None.
        stop_s: path coordinate of the stop line (front bumper stops there), or None.
        speed: (min, max) cruising speed (m/s).
        rate: mean arrivals per second at ``start``.
    """

    kind: str
    start: np.ndarray
    heading: float
    length: float
    road: int
    junction: tuple[float, float] | None
    stop_s: float | None
    speed: tuple[float, float]
    rate: float

    def point(self, s) -> np.ndarray:
        s = np.asarray(s, dtype=np.float64)
        return self.start + s[..., None] * np.array([np.cos(self.heading), np.sin(self.heading)])


@dataclass
class Agent:
    """A road user on a path. ``hold`` = (first, end) frames during which it does not move."""

    track_id: int
    spec: ActorSpec
    path: int
    s: float
    speed: float
    hold: tuple[int, int] = (0, 0)
    travelled: float = 0.0


@dataclass(frozen=True)
class ActorState:
    """One road user in one frame: position (x, y) in W of its local origin, yaw, gait phase
    (a multiple of 2 pi / :data:`GAIT_POSES`)."""

    track_id: int
    spec: ActorSpec
    x: float
    y: float
    yaw: float
    phase: float


@dataclass(frozen=True)
class TrafficConfig:
    """Traffic parameters.

    Attributes:
        frame_interval_s: simulated seconds between consecutive frames.
        density: multiplies every arrival rate (the default 1.5 gives about 8-30 visible road
            users per frame; DAIR-V2X-I averages dozens of labelled objects per frame).
        stopped_vehicle_fraction: if > 0, a vehicle is parked in view for this fraction of
            the frames (from the first frame on), then drives off.
        warmup_s: simulated seconds before the first frame, so roads start populated.
        max_step_s: longest simulation step (s); frames further apart are simulated in
            equal steps no longer than this.
    """

    frame_interval_s: float = 1.0
    density: float = 1.5
    stopped_vehicle_fraction: float = 0.0
    warmup_s: float = 40.0
    max_step_s: float = 1.0

    @property
    def substeps(self) -> int:
        """Simulation steps per frame interval.

        >>> TrafficConfig(frame_interval_s=30.0).substeps, TrafficConfig(frame_interval_s=0.5).substeps
        (30, 1)
        """
        return max(1, int(np.ceil(self.frame_interval_s / self.max_step_s - 1e-9)))

    @property
    def step_s(self) -> float:
        """Length of one simulation step (s): ``frame_interval_s / substeps``."""
        return self.frame_interval_s / self.substeps


def build_paths(layout: Layout) -> list[Path]:
    """Lanes, cyclist strips, sidewalk bands and zebra crossings of a layout."""
    paths = []
    reach = TRAFFIC_REACH_M
    for i, road in enumerate(layout.roads):
        hw, lw = road.half_width, road.lane_width
        junction = None
        if len(layout.roads) > 1:
            j = max(abs(o.half_width / max(abs(np.sin(o.heading - road.heading)), 0.2)) for k, o in
                    enumerate(layout.roads) if k != i) + 1.5
            junction = (reach - j, reach + j)
        for sign in (1, -1):
            heading = road.heading + (0.0 if sign == 1 else np.pi)
            stop = None
            if junction is not None:  # before the zebra (layout.py paints the line 0.2 m further)
                stop = reach - layout.junction_half_length(i) - 6.7
            elif road.crossing_at:
                stop = reach + sign * road.crossing_at[0] - 4.2
            for k in range(road.lanes_each_way):
                # the outer lane keeps 0.35 m more room for the cyclist strip at the curb
                offset = -sign * ((k + 0.5) * lw - (0.35 if k == road.lanes_each_way - 1 else 0.0))
                start = road.point(np.array(-sign * reach), np.array(offset))
                speed = (8.0, 14.0) if k == 0 else (6.0, 11.0)
                share = _MINOR_ROAD_SHARE if i > 0 else 1.0
                paths.append(Path("vehicle", start, heading, 2 * reach, i, junction, stop, speed, 0.24 * share))
            start = road.point(np.array(-sign * reach), np.array(-sign * (hw - 0.3)))
            paths.append(Path("cyclist", start, heading, 2 * reach, i, junction, stop, (3.0, 6.0), 0.015))
            lo, hi = hw + 1.0, road.outer - 0.4
            band = lo + (hi - lo) * (0.75 if sign == 1 else 0.25)
            for side in (1, -1):
                for a0, a1 in _walk_segments(layout, i):
                    start = road.point(np.array(a0 if sign == 1 else a1), np.array(side * band))
                    paths.append(Path("walker", start, heading, abs(a1 - a0), i, None, None, (1.0, 1.7), 0.003))
        for c in road.crossing_at if junction is None else ():
            for sign in (1, -1):
                start = road.point(np.array(c + 0.6 * sign), np.array(-sign * (hw + 0.5)))
                heading = road.heading + sign * np.pi / 2
                paths.append(Path("crosser", start, heading, 2 * (hw + 0.5), i, None, None, (1.1, 1.5), 0.01))
    return paths


def _walk_segments(layout: Layout, i: int) -> list[tuple[float, float]]:
    """Along ranges of road ``i``'s sidewalks that stay outside the intersection."""
    if len(layout.roads) == 1:
        return [(-TRAFFIC_REACH_M, TRAFFIC_REACH_M)]
    j = layout.junction_half_length(i) + 3.0
    return [(-TRAFFIC_REACH_M, -j), (j, TRAFFIC_REACH_M)]


class Traffic:
    """Deterministic traffic simulation of one scene; :meth:`states` gives frame t's road users.

    Internally time is the step index k (frame t is step ``t * config.substeps``).
    """

    def __init__(self, layout: Layout, frames: int, config: TrafficConfig, seed: int, in_view=None):
        self.layout, self.config, self.frames = layout, config, frames
        self.paths = build_paths(layout)
        self.rng = np.random.default_rng(seed)
        self.signal_offset = float(self.rng.uniform(0, SIGNAL_CYCLE_S))
        self.agents: list[Agent] = []
        self.next_track = 0
        self.parked: int | None = None
        self._frames: list[list[ActorState]] = []
        self._run(in_view)

    def states(self, t: int) -> list[ActorState]:
        """Road users of frame ``t`` (0 <= t < frames), ordered by track id."""
        return self._frames[t]

    def signal_phase(self, t: int) -> float:
        """Seconds into the signal cycle (:data:`SIGNAL_CYCLE_S`) at frame ``t``."""
        return self._phase(t * self.config.substeps)

    def _phase(self, k: int) -> float:
        return (k * self.config.step_s + self.signal_offset) % SIGNAL_CYCLE_S

    # -- simulation -------------------------------------------------------------------------
    def _spawn(self, path_index: int, s: float, hold=(0, 0)) -> Agent:
        path = self.paths[path_index]
        if path.kind == "vehicle":
            spec = draw_vehicle(self.rng)
        else:
            spec = draw_actor("cyclist" if path.kind == "cyclist" else "pedestrian", self.rng)
        agent = Agent(self.next_track, spec, path_index, s, float(self.rng.uniform(*path.speed)), hold)
        self.next_track += 1
        self.agents.append(agent)
        return agent

    def _populate(self) -> None:
        """Initial road users spread along every path (before the warm-up)."""
        for p, path in enumerate(self.paths):
            if path.kind == "crosser" or path.rate * self.config.density <= 0:
                continue
            s = float(self.rng.uniform(0, 30))
            while s < path.length:
                agent = self._spawn(p, s)
                if self._blocked_at_spawn(agent, ignore=agent):
                    self.agents.remove(agent)
                s += float(self.rng.exponential(np.mean(path.speed) / (path.rate * self.config.density)))
                s += 2 * agent.spec.length + _GAP_M[path.kind]

    def _blocked_at_spawn(self, agent: Agent, ignore=None) -> bool:
        others = [a for a in self.agents if a.path == agent.path and a is not ignore]
        return any(abs(a.s - agent.s) < (a.spec.length + agent.spec.length) / 2 + _GAP_M[self.paths[a.path].kind]
                   for a in others)

    def _occupies(self, agent: Agent, lo: float, hi: float) -> bool:
        half = agent.spec.length / 2
        return agent.s + half > lo and agent.s - half < hi

    def _junction_busy(self) -> set[int]:
        """Roads with a vehicle or cyclist past its stop line and not yet out of the junction."""
        busy = set()
        for a in self.agents:
            path = self.paths[a.path]
            if path.junction is not None and self._occupies(a, path.stop_s, path.junction[1]):
                busy.add(path.road)
        return busy

    def _must_wait(self, path: Path, k: int, busy: set[int], crossing: set[int]) -> bool:
        """Whether road users of ``path`` must wait at its stop line in step ``k``.

        ``busy``: roads whose junction part is occupied; ``crossing``: roads with pedestrians
        on (or about to step onto) a zebra crossing (both at the step's start).
        """
        if path.junction is None:
            return path.road in crossing
        if busy - {path.road}:
            return True
        lo, hi = _GREEN_S[min(path.road, 1)]
        return not lo <= self._phase(k) < hi

    def _step(self, k: int) -> None:
        dt = self.config.step_s
        busy = self._junction_busy()
        crossing = {self.paths[a.path].road for a in self.agents if self.paths[a.path].kind == "crosser"}
        lanes: dict[int, list[Agent]] = {}
        for a in self.agents:
            lanes.setdefault(a.path, []).append(a)
        for p, path in enumerate(self.paths):
            wait = path.stop_s is not None and self._must_wait(path, k, busy, crossing)
            lane = sorted(lanes.get(p, []), key=lambda a: -a.s)
            leader_s, leader_len = None, 0.0
            for a in lane:
                held = a.hold[0] <= k < a.hold[1]
                target = a.s if held else a.s + a.speed * dt
                if leader_s is not None:
                    target = min(target, leader_s - (leader_len + a.spec.length) / 2 - _GAP_M[path.kind])
                front = a.s + a.spec.length / 2
                if wait and front <= path.stop_s + 1e-6:
                    target = min(target, path.stop_s - a.spec.length / 2)
                target = max(target, a.s)
                a.travelled += target - a.s
                a.s = target
                leader_s, leader_len = a.s, a.spec.length
        self.agents = [a for a in self.agents if a.s - a.spec.length / 2 <= self.paths[a.path].length]
        self._arrivals(k)

    def _arrivals(self, k: int) -> None:
        dt = self.config.step_s
        for p, path in enumerate(self.paths):
            if self.rng.random() >= 1.0 - np.exp(-path.rate * self.config.density * dt):
                continue
            if path.kind == "crosser" and not self._crossing_clear(path):
                continue
            hold = (k, k + 3) if path.kind == "crosser" else (0, 0)  # 3 steps at the kerb
            agent = self._spawn(p, 0.0, hold)
            if self._blocked_at_spawn(agent, ignore=agent):
                self.agents.remove(agent)
                self.next_track -= 1

    def _crossing_clear(self, crosser_path: Path) -> bool:
        """No vehicle or cyclist of the crossed road is near the zebra."""
        centre = crosser_path.point(crosser_path.length / 2)
        for a in self.agents:
            path = self.paths[a.path]
            if path.kind in ("vehicle", "cyclist") and path.road == crosser_path.road:
                if np.linalg.norm(path.point(a.s) - centre) < 12.0 + a.spec.length:
                    return False
        return True

    def _park_vehicle(self, in_view) -> None:
        """Place the held vehicle on a lane point that ``in_view`` accepts, outer lanes first.

        ``in_view(points (N, 2), strict) -> (N,) bool`` says which W points the camera sees
        (``strict``: in the central part of the image). Among accepted points away from stop
        lines and the junction it takes the one nearest to 30 m from the camera foot,
        relaxing first the lane, then the view, then the distance to stop lines.
        """
        s_grid = np.linspace(0, 2 * TRAFFIC_REACH_M, 481)
        best = None
        for strict, outer, clear_m in ((True, True, 15.0), (True, False, 15.0), (False, False, 15.0),
                                       (False, False, 0.0)):
            for p, path in enumerate(self.paths):
                road = self.layout.roads[path.road]
                lane_offset = abs(road.coordinates(path.start)[1])
                if path.kind != "vehicle" or (outer and lane_offset < road.half_width - road.lane_width):
                    continue
                points = path.point(s_grid)
                ok = in_view(points, strict)
                if path.stop_s is not None and clear_m:
                    ok &= np.abs(s_grid - path.stop_s) > clear_m
                if path.junction is not None:  # never between the stop line and the junction's exit
                    ok &= (s_grid < path.stop_s - 8.0) | (s_grid > path.junction[1] + 8.0)
                cost = np.where(ok, np.abs(np.linalg.norm(points, axis=1) - 30.0), np.inf)
                k = int(np.argmin(cost))
                if np.isfinite(cost[k]) and (best is None or cost[k] < best[0]):
                    best = (float(cost[k]), p, float(s_grid[k]))
            if best is not None:
                break
        if best is None:
            raise ValueError("no lane point in view to park a vehicle on")
        _, p, s = best
        # frames 0 .. held - 1 show it at the same place; it moves off after frame held - 1
        held = max(1, int(round(self.config.stopped_vehicle_fraction * self.frames)))
        self.agents = [a for a in self.agents if not (a.path == p and abs(a.s - s) < a.spec.length + 8.0)]
        agent = self._spawn(p, s, hold=(-10**9, (held - 1) * self.config.substeps))
        self.parked = agent.track_id

    def _run(self, in_view) -> None:
        self._populate()
        warm = int(round(self.config.warmup_s / self.config.step_s))
        for k in range(-warm, 0):
            self._step(k)
        if self.config.stopped_vehicle_fraction > 0:
            self._park_vehicle(in_view if in_view is not None else (lambda xy, strict: np.ones(len(xy), dtype=bool)))
        n = self.config.substeps
        for t in range(self.frames):
            self._frames.append([self._state(a, t) for a in sorted(self.agents, key=lambda a: a.track_id)])
            for k in range(t * n, (t + 1) * n):
                self._step(k)

    def _state(self, agent: Agent, t: int) -> ActorState:
        path = self.paths[agent.path]
        x, y = path.point(agent.s)
        stride = _STRIDE_M.get(agent.spec.category)
        pose_index = int(np.floor(GAIT_POSES * agent.travelled / stride)) % GAIT_POSES if stride else 0
        phase = 2 * np.pi * pose_index / GAIT_POSES
        return ActorState(agent.track_id, agent.spec, float(x), float(y), float(path.heading), float(phase))
