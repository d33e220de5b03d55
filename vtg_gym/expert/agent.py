"""``ExpertAgent``: the privileged autopilot behind the ``expert`` agent name."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from vtg_gym.expert.config import ExpertConfig
from vtg_gym.expert.lateral import lookahead_distance, point_at, pure_pursuit_angle
from vtg_gym.expert.longitudinal import SpeedController, curve_speed_limit, route_curvature
from vtg_gym.expert.junctions import junction_gate, route_junctions
from vtg_gym.expert.obstacles import heading_box_limit, obstacle_limit
from vtg_gym.strict import check_keys


@dataclass(frozen=True)
class ExpertDecision:
    """What the expert decided at its last step (for analysis and tests)."""

    target_speed_m_s: float
    curve_limit_m_s: float
    obstacle_limit_m_s: float
    obstacle_distance_m: float
    lookahead_m: float
    steer_angle_rad: float


class ExpertAgent:
    """Privileged autopilot: pure pursuit on the lane centre, PI speed control, curve slow-down,
    car following and stopping for pedestrians and vehicles in its path (see ``vtg_gym.expert``).

    It reads ``env.unwrapped.privileged()``; ``act`` ignores the observation, so it does not need the
    camera. ``ExpertAgent(**options)`` takes the fields of :class:`ExpertConfig` (or ``config=``).
    """

    needs_camera = False

    def __init__(self, config: ExpertConfig | None = None, **options: Any):
        if config is not None and options:
            raise ValueError("pass either config= or ExpertConfig options, not both")
        if config is None:
            check_keys(ExpertConfig, options, "ExpertAgent options")
            config = ExpertConfig(**options)
        self.config = config
        self._env = None
        self._route = None
        self._curvature = None
        self._speed: SpeedController | None = None
        self._s_rear = 0.0
        self.last: ExpertDecision | None = None

    def reset(self, env: gym.Env) -> None:
        base = env.unwrapped
        if not hasattr(base, "privileged"):
            raise TypeError(f"the expert needs a vtg_gym driving env with privileged(), got {type(base).__name__}")
        self._env = base
        st = base.privileged()
        self._route = st.route
        self._curvature = route_curvature(st.route, self.config.curvature_window_m)
        cfg = self.config
        self._speed = SpeedController(st.vehicle, cfg.speed_kp_per_s, cfg.speed_ki_per_s2, cfg.integral_limit_m)
        graph = getattr(getattr(base, "town", None), "graph", None)
        self._junctions = route_junctions(st.route, graph) if (cfg.junction_gate and graph is not None) else []
        self._s_rear = 0.0
        self.last = None

    def act(self, obs: dict[str, Any] | None = None, info: dict[str, Any] | None = None) -> np.ndarray:
        if self._env is None:
            raise RuntimeError("call ExpertAgent.reset(env) after env.reset() before act()")
        st = self._env.privileged()
        if st.route is not self._route:  # the env was reset without telling us
            self.reset(self._env)
        cfg, spec, ego, route = self.config, st.vehicle, st.ego, st.route
        v = float(ego.speed)
        fwd = np.array([np.cos(ego.yaw), np.sin(ego.yaw)])
        rear = ego.position[:2] - fwd * (spec.wheelbase_m / 2.0)
        self._s_rear = route.project(rear, ego.yaw, s_hint=self._s_rear).s
        ld = lookahead_distance(v, cfg.lookahead_min_m, cfg.lookahead_gain_s, cfg.lookahead_max_m)
        delta = pure_pursuit_angle(rear, ego.yaw, point_at(route, self._s_rear + ld), spec.wheelbase_m)
        if cfg.yaw_damping and v > 1.0:
            implied = float(np.arctan(ego.yaw_rate * spec.wheelbase_m / v))
            delta = delta + cfg.yaw_damping * (delta - implied)
        steer = float(np.clip(delta / spec.max_steer_rad, -1.0, 1.0))

        cruise = (cfg.target_speed_kmh if cfg.target_speed_kmh is not None else st.config.target_speed_kmh) / 3.6
        s = st.route_progress_m
        v_curve = curve_speed_limit(route, self._curvature, s, spec.length_m / 2.0, cfg.preview_m,
                                    cfg.max_lateral_accel_m_s2, cfg.min_curve_speed_kmh / 3.6, cfg.comfort_decel_m_s2)
        ob = obstacle_limit(route, s, v, spec.length_m, spec.width_m, st.obstacles, cfg)
        box = heading_box_limit(ego.position, ego.yaw, v, spec.length_m, spec.width_m, st.obstacles, cfg)
        if box.speed_m_s < ob.speed_m_s or box.required_decel_m_s2 > ob.required_decel_m_s2:
            ob = box if box.speed_m_s <= ob.speed_m_s else type(ob)(ob.speed_m_s, box.required_decel_m_s2,
                                                                      ob.distance_m, ob.blocker)
        gate = junction_gate(route, self._junctions, s + spec.length_m / 2.0, st.obstacles, spec.width_m,
                             cfg.preview_m) if self._junctions and st.obstacles else np.inf
        if np.isfinite(gate):
            room = max(gate - cfg.stop_line_m, 0.0)
            need = v * v / (2.0 * room) if room > 0.1 else 0.0
            v_gate = float(np.sqrt(2.0 * cfg.comfort_decel_m_s2 * room))
            if v_gate < ob.speed_m_s:  # brake up to max_gate_decel_m_s2 to wait outside the junction
                ob = type(ob)(v_gate, max(ob.required_decel_m_s2, min(need, cfg.max_gate_decel_m_s2)), gate, None)
        target = min(cruise, v_curve, ob.speed_m_s)
        need = ob.required_decel_m_s2 if ob.required_decel_m_s2 > cfg.comfort_decel_m_s2 else 0.0
        throttle, brake = self._speed.control(target, v, st.config.dt, min_decel=need)
        self.last = ExpertDecision(target, v_curve, ob.speed_m_s, ob.distance_m, ld, delta)
        return np.array([steer, throttle, brake], dtype=np.float32)
