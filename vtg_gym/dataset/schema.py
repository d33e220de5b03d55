"""The fields of a recorded episode: names, dtypes, shapes and units.

One episode is a sequence of ``T`` control steps. Step ``t`` holds what the agent observed at ``t``
(the camera image, the ego state, the command) and what was done at ``t`` (the action applied to
the vehicle, which includes the AddNoise perturbation, and the expert's own un-noised action: the
label). All poses are in the town's world frame: x east, y north, z up, metres; yaw in radians,
counter-clockwise from +x.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vtg_gym.outcome import OUTCOMES  # noqa: F401  (re-exported: the attrs' outcome values)


@dataclass(frozen=True)
class Field:
    """One per-step array of an episode: ``shape`` excludes the leading time axis."""

    dtype: str
    shape: tuple[int, ...]
    doc: str


#: Per-step arrays. ``image`` has shape (H, W, 3) given by the episode's camera resolution.
STEP_FIELDS: dict[str, Field] = {
    "image": Field("uint8", (-1, -1, 3), "front camera RGB, HxWx3"),
    "position": Field("float64", (3,), "ego position x, y, z in the world frame [m]"),
    "yaw": Field("float64", (), "ego heading, counter-clockwise from +x [rad]"),
    "speed": Field("float32", (), "ego forward speed [m/s]"),
    "command": Field("int8", (), "high-level command: 0 turn left, 1 turn right, 2 keep straight"),
    "action": Field("float32", (3,), "applied steer [-1,1], throttle [0,1], brake [0,1] (noise included)"),
    "expert_action": Field("float32", (3,), "the expert's own un-noised action: the imitation label"),
    "noise": Field("bool", (), "True while an AddNoise perturbation is active"),
    "collision": Field("int8", (), "contact class this step: 0 none, 1 static, 2 vehicle, 3 pedestrian"),
    "lane_offset": Field("float32", (), "signed distance from the route's lane centre, left positive [m]"),
    "heading_error": Field("float32", (), "ego yaw minus lane direction, wrapped to [-pi, pi) [rad]"),
    "route_completion": Field("float32", (), "fraction of the route driven, 0..1"),
    "reward": Field("float32", (), "the env's reward for this step"),
    "time": Field("float64", (), "simulated time since reset [s]"),
}

#: Per-step arrays a writer may add (the collector always does): read them with ``name in ep.keys()``.
OPTIONAL_STEP_FIELDS: dict[str, Field] = {
    "expert_plan": Field("float32", (22, 3), "the expert's intended trajectory from this step "
                                             "(vtg_gym.expert.plan): 22 points 2 steps apart, (x right [m], "
                                             "y forward [m], v [m/s]) in the body frame: the trajectory label "
                                             "in any state, whoever drives"),
    "odometry": Field("float32", (3,), "the env's odometry observation: x forward, y left [m] and yaw [rad] "
                                       "relative to the episode's start pose"),
    "driver": Field("int8", (), "who chose this step's action: 0 the labeller (the expert), 1 the agent "
                                "being trained (DAgger collection)"),
    "semantic": Field("uint8", (-1, -1), "per-pixel semantic class of ``image`` (vtg_gym.render.labels."
                                         "SEMANTIC_CLASSES: lot, road, sidewalk, marking, object, sky, vehicle, "
                                         "pedestrian), HxW (python -m vtg_gym.collect --semantic)"),
}

#: Episode-level attributes (JSON-serialisable), written next to the arrays.
EPISODE_ATTRS: dict[str, str] = {
    "episode_id": "index of the episode in its dataset",
    "seed": "the reset seed: it fixes start, goal, route, traffic and appearance",
    "town": "town name, e.g. Town01",
    "vehicle": "vehicle name, e.g. car",
    "weather": "weather preset name",
    "traffic": "empty or dynamic",
    "noise": "whether AddNoise was on while recording",
    "outcome": "success, collision, timeout or off_route",
    "dt": "control period [s]",
    "route_length": "length of the planned route [m]",
    "camera": "camera resolution, horizontal field of view and mount: {height, width, fov_deg, "
              "mount_forward_m, mount_height_m, pitch_deg}",
    # Written by ``python -m vtg_gym.collect`` (optional for other writers):
    "agent": "the driver that recorded the episode, e.g. expert",
    "steps": "number of control steps T",
    "distance_m": "path length driven by the ego (sum of its position steps) [m]",
    "duration_s": "simulated duration T * dt [s]",
    "route_completion": "fraction of the route driven at the end, 0..1",
    "collision": "contact class that ended the episode, or none",
    "noise_period_s": "AddNoise period while recording [s] (null without noise)",
    "noise_events": "number of AddNoise perturbations begun in the episode",
    "noise_config": "the AddNoise options: period, durations, magnitudes, shape",
    "condition_index": "index of the episode among those of its (town, vehicle, traffic, weather)",
    "labeller": "the agent whose actions and plans are the labels, when another agent drives (DAgger)",
    "agent_steps": "steps on which the agent (not the labeller) chose the action",
}

#: The observation after the last step (the episode's terminal observation), stored once per episode
#: as ``final/<name>`` when the writer has it; same dtypes and units as the per-step fields.
FINAL_FIELDS = ("image", "position", "yaw", "speed", "command", "odometry")



def field_spec(name: str) -> Field:
    """The ``Field`` of a required or optional per-step array."""
    return STEP_FIELDS[name] if name in STEP_FIELDS else OPTIONAL_STEP_FIELDS[name]


def validate_steps(steps: dict[str, np.ndarray]) -> int:
    """Check that ``steps`` has every required field (and only known optional ones) with a consistent
    length; return that length.

    Raises ValueError naming the missing, unknown or malformed field.
    """
    missing = sorted(set(STEP_FIELDS) - set(steps))
    unknown = sorted(set(steps) - set(STEP_FIELDS) - set(OPTIONAL_STEP_FIELDS))
    if missing or unknown:
        raise ValueError(f"episode fields: missing {missing}, unknown {unknown}; expected {sorted(STEP_FIELDS)} "
                         f"and optionally {sorted(OPTIONAL_STEP_FIELDS)}")
    lengths = {name: len(arr) for name, arr in steps.items()}
    if len(set(lengths.values())) != 1:
        raise ValueError(f"episode fields have different lengths: {lengths}")
    for name in steps:
        spec = field_spec(name)
        arr = np.asarray(steps[name])
        want = spec.shape
        got = arr.shape[1:]
        if len(got) != len(want) or any(w not in (-1, g) for w, g in zip(want, got)):
            raise ValueError(f"field {name!r}: shape {arr.shape} does not match (T, *{want})")
    return next(iter(lengths.values()))
