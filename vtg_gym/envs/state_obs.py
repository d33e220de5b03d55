"""The ``observation="state"`` vector: kinematic features for privileged RL (highway-env's
Kinematics observation is the model), one float32 per row of ``STATE_FEATURES``.

Each feature is its quantity divided by its scale, so most lie in [-1, 1]; the vector is clipped to
``[-STATE_BOUND, STATE_BOUND]`` (a lane offset of 15 m, the off-route limit, is 7.5). "Ahead" points
lie on the route at the given arc length past the ego's projection; their x, y are in the ego's body
frame (x forward, y left). The *corridor* is the route's lane, as wide as the ego plus the other road
user, from the ego's front bumper to ``CORRIDOR_RANGE_M`` ahead; a road user in it is the nearest by
gap along the route, per kind (vehicle, pedestrian). With none, the gap reads 1 (``CORRIDOR_RANGE_M``)
and the closing speed 0.

A road user *crossing into* the corridor is one outside it now whose predicted footprint (along its
``Obstacle.path`` when the traffic tells it, else at constant velocity: ``vtg_gym.traffic.prediction.predict``)
enters the corridor within ``CROSSING_HORIZON_S``: per kind, the one that enters first gives the gap
along the route to where it enters and the time until it does. With none, both read 1. These are the
features that let a policy see a pedestrian stepping out, or a car about to cross a junction, before it
is in the way (the last four rows, appended so a policy trained on the first 18 can be widened, see
``agents.rl.train_sb3.init_weights``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vtg_gym.geometry import wrap_angle
from vtg_gym.routing.command import COMMAND_NAMES
from vtg_gym.routing.route import Route
from vtg_gym.traffic.base import Obstacle
from vtg_gym.traffic.corridor import track_against_route
from vtg_gym.traffic.prediction import predict
from vtg_gym.vehicles.spec import VehicleSpec
from vtg_gym.vehicles.vehicle import VehicleState
from vtg_gym.collision import CollisionClass

AHEAD_M = (5.0, 10.0, 20.0, 30.0)  #: route look-ahead distances [m]
CORRIDOR_RANGE_M = 50.0  #: how far ahead road users count [m]
STATE_BOUND = 10.0  #: every feature is clipped to +-this
CROSSING_HORIZON_S = 4.0  #: how far ahead in time a road user's crossing into the corridor counts [s]
CROSSING_STEP_S = 0.25  #: the time step of that prediction [s]
_KINDS = (("vehicle", CollisionClass.VEHICLE), ("pedestrian", CollisionClass.PEDESTRIAN))


@dataclass(frozen=True)
class StateFeature:
    name: str
    unit: str
    scale: float
    meaning: str


def _features() -> tuple[StateFeature, ...]:
    rows = [
        StateFeature("speed", "m/s", 40 / 3.6, "forward speed / the 40 km/h target"),
        StateFeature("lane_offset", "m", 2.0, "offset from the route's centre line, left positive"),
        StateFeature("heading_error", "rad", np.pi, "ego yaw minus route yaw, wrapped to [-pi, pi)"),
    ]
    for d in AHEAD_M:
        rows.append(StateFeature(f"route_heading_{d:g}m", "rad", np.pi,
                                 f"route heading {d:g} m ahead relative to the ego's yaw (left positive)"))
        rows.append(StateFeature(f"route_y_{d:g}m", "m", d, f"lateral position (body y) of the route point {d:g} m ahead"))
    rows += [StateFeature(f"command_{c}", "1", 1.0, f"1 when the command is {c}, else 0")
             for c in COMMAND_NAMES]
    for kind, _ in _KINDS:
        rows.append(StateFeature(f"{kind}_gap", "m", CORRIDOR_RANGE_M,
                                 f"bumper-to-body gap to the nearest {kind} in the corridor (1: none)"))
        rows.append(StateFeature(f"{kind}_closing_speed", "m/s", 10.0,
                                 f"ego speed minus that {kind}'s speed along the route (0: none)"))
    for kind, _ in _KINDS:
        rows.append(StateFeature(f"{kind}_crossing_gap", "m", CORRIDOR_RANGE_M,
                                 f"gap along the route to where the first {kind} to cross into the corridor "
                                 "enters it (1: none)"))
        rows.append(StateFeature(f"{kind}_crossing_time", "s", CROSSING_HORIZON_S,
                                 f"time until that {kind} enters the corridor (1: none within the horizon)"))
    return tuple(rows)


STATE_FEATURES: tuple[StateFeature, ...] = _features()
STATE_SIZE = len(STATE_FEATURES)
_SCALES = np.array([f.scale for f in STATE_FEATURES], np.float64)


def _nearest_in_corridor(route: Route, s_ego: float, ego: VehicleState, spec: VehicleSpec,
                         obstacles: list[Obstacle], kind: CollisionClass) -> tuple[float, float]:
    """(gap [m], closing speed [m/s]) to the nearest road user of ``kind`` in the corridor."""
    best = (CORRIDOR_RANGE_M, 0.0)
    front = s_ego + spec.length_m / 2
    for ob in obstacles:
        if ob.kind != kind:
            continue
        xy = np.asarray(ob.position, float)
        if np.linalg.norm(xy - ego.position[:2]) > CORRIDOR_RANGE_M + 10.0:
            continue
        proj = route.project(xy, ob.yaw, s_hint=s_ego, back_m=0.0, ahead_m=CORRIDOR_RANGE_M + 5.0)
        rel = wrap_angle(ob.yaw - route.yaw[proj.index])
        c, s = abs(np.cos(rel)), abs(np.sin(rel))
        half_along = c * ob.length / 2 + s * ob.width / 2
        half_across = s * ob.length / 2 + c * ob.width / 2
        if abs(proj.lateral) > spec.width_m / 2 + half_across:
            continue
        gap = proj.s - half_along - front
        if proj.s <= s_ego or gap >= best[0]:
            continue
        t = np.array([np.cos(route.yaw[proj.index]), np.sin(route.yaw[proj.index])])
        best = (max(gap, 0.0), float(ego.speed - t @ np.asarray(ob.velocity, float)))
    return best


def _first_crossings(route: Route, s_ego: float, ego: VehicleState, spec: VehicleSpec,
                     obstacles: list[Obstacle]) -> dict[CollisionClass, tuple[float, float]]:
    """Per kind of ``_KINDS``: (gap [m], time [s]) to the first road user of that kind predicted to
    cross into the corridor (the route window is built once for all kinds)."""
    best = {kind: (CORRIDOR_RANGE_M, CROSSING_HORIZON_S) for _, kind in _KINDS}
    front = s_ego + spec.length_m / 2
    lo = int(np.searchsorted(route.s, front))
    hi = int(np.searchsorted(route.s, front + CORRIDOR_RANGE_M))
    if hi - lo < 2:
        return best
    pts, yaw, s = route.xy[lo:hi], route.yaw[lo:hi], route.s[lo:hi]
    tangent = np.stack([np.cos(yaw), np.sin(yaw)], 1)
    times = np.arange(0.0, CROSSING_HORIZON_S + 1e-9, CROSSING_STEP_S)
    for ob in obstacles:
        if ob.kind not in best:
            continue
        reach = CORRIDOR_RANGE_M + float(np.hypot(*ob.velocity)) * CROSSING_HORIZON_S + ob.length
        if np.linalg.norm(np.asarray(ob.position, float) - ego.position[:2]) > reach:
            continue
        centres, ob_yaw = predict(ob, times)  # J x 2, J
        near, lateral, along, half_across, half_along, _ = track_against_route(
            pts, yaw, tangent, centres, ob_yaw, ob.length, ob.width)
        inside = (lateral < spec.width_m / 2 + half_across) & (np.abs(along) < half_along + 1.0)
        if inside[0] or not inside.any():
            continue  # in the corridor now (the gap features above) or never within the horizon
        j = int(np.argmax(inside))
        gap = max(float(s[near[j]] + along[j] - half_along[j] - front), 0.0)
        if (times[j], gap) < (best[ob.kind][1], best[ob.kind][0]):
            best[ob.kind] = (gap, float(times[j]))
    return best


def state_vector(route: Route, s_ego: float, lateral: float, heading_error: float, command: int,
                 ego: VehicleState, spec: VehicleSpec, obstacles: list[Obstacle]) -> np.ndarray:
    """The ``STATE_FEATURES`` of one step, scaled and clipped, float32[STATE_SIZE]."""
    c, s = np.cos(ego.yaw), np.sin(ego.yaw)
    values = [ego.speed, lateral, heading_error]
    for d in AHEAD_M:
        i = route.index_at(s_ego + d)
        dx, dy = route.xy[i] - ego.position[:2]
        values += [wrap_angle(route.yaw[i] - ego.yaw), -s * dx + c * dy]
    values += [float(command == k) for k in range(len(COMMAND_NAMES))]
    for _, kind in _KINDS:
        values += list(_nearest_in_corridor(route, s_ego, ego, spec, obstacles, kind))
    crossings = _first_crossings(route, s_ego, ego, spec, obstacles)
    for _, kind in _KINDS:
        values += list(crossings[kind])
    out = np.asarray(values, np.float64) / _SCALES
    return np.clip(out, -STATE_BOUND, STATE_BOUND).astype(np.float32)


def feature_table() -> str:
    """The features as a markdown table (for the env card and the README)."""
    lines = ["| # | feature | unit | divided by | meaning |", "|---|---|---|---|---|"]
    lines += [f"| {i} | `{f.name}` | {f.unit} | {f.scale:.4g} | {f.meaning} |" for i, f in enumerate(STATE_FEATURES)]
    return "\n".join(lines)
