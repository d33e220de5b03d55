"""``ExpertAgent``: the privileged autopilot behind the ``expert`` agent name."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from vtg_gym.agent import EpisodeDescription
from vtg_gym.envs.privileged_info import PRIVILEGED_KEY, route_key, state_from_info
from vtg_gym.expert.config import ExpertConfig
from vtg_gym.expert.conflicts import corridor_hits, yield_limit
from vtg_gym.expert.lateral import lookahead_distance, point_at, pure_pursuit_angle
from vtg_gym.expert.longitudinal import SpeedController, curve_speed_limit, route_curvature
from vtg_gym.expert.junctions import JunctionSpan, junction_gate, route_junctions
from vtg_gym.expert.obstacles import NO_LIMIT, ObstacleLimit, combine, obstacle_limit, sweep_limit
from vtg_gym.expert.paths import arrival_times, ego_size, rollout, route_poses
from vtg_gym.expert.plan import PlanConfig, expert_plan
from vtg_gym.strict import config_or_options
from vtg_gym.town import load_town
from vtg_gym.traffic.base import Obstacle
from vtg_gym.collision import CollisionClass


@dataclass(frozen=True)
class ExpertDecision:
    """What the expert decided at its last step (for analysis and tests)."""

    target_speed_m_s: float
    curve_limit_m_s: float
    obstacle_limit_m_s: float
    obstacle_distance_m: float
    lookahead_m: float
    steer_angle_rad: float
    reason: str = ""  # what set the obstacle limit: "path", "sweep", "yield", "gate" or "" (nothing)
    deadlock_breaker: bool = False  # creeping on out of a standoff (see ExpertConfig.deadlock_wait_s)
    blocker: Obstacle | None = None  # whom the obstacle limit is for (None: nobody, or the junction gate)
    required_decel_m_s2: float = 0.0  # braking harder than comfortable that the obstacle limit needs [m/s^2]


class ExpertAgent:
    """Privileged autopilot: pure pursuit on the lane centre, PI speed control, curve slow-down,
    car following and stopping for pedestrians and vehicles in its path (see ``vtg_gym.expert``).

    It is a function of ``(obs, info)``: it reads ``info["privileged"]`` of an env made with
    ``privileged_info=True`` (``needs_privileged``; any process, any wrappers). The older call
    ``reset(env)`` still works in-process: it then reads ``env.unwrapped.privileged()`` (the two give
    the same actions). ``act`` ignores the observation, so it does not need the camera. ``ExpertAgent(**options)`` takes the fields of :class:`ExpertConfig` (or ``config=``).
    """

    needs_camera = False
    needs_privileged = True

    def __init__(self, config: ExpertConfig | None = None, **options: Any):
        self.config = config_or_options(ExpertConfig, config, options, "ExpertAgent")
        self._env = None
        self._episode = None
        self._route = None
        self._curvature = None
        self._speed: SpeedController | None = None
        self._s_rear = 0.0
        self._standing_s = 0.0
        self._breaker_left_m = 0.0
        self.last: ExpertDecision | None = None
        self._last_state = None

    def reset(self, episode: EpisodeDescription | gym.Env | None = None) -> None:
        """Start an episode (after ``env.reset()``). ``reset(description)`` or ``reset()``: ``act(obs,
        info)`` reads ``info["privileged"]`` (an env made with ``privileged_info=True``) and notices new
        episodes by itself. ``reset(env)`` (the older, in-process call): read ``env.unwrapped.privileged()``
        from now on."""
        self._env = None
        self._episode = None
        self._route = None
        if episode is None:
            return
        if isinstance(episode, EpisodeDescription):
            if not episode.privileged_info:
                raise ValueError("the expert reads info['privileged']: make its env with privileged_info=True "
                                 "(the benchmark and the collector do so for agents with needs_privileged)")
            return
        base = episode.unwrapped
        if not hasattr(base, "privileged"):
            raise TypeError(f"the expert needs a vtg_gym driving env with privileged(), got {type(base).__name__}")
        self._env = base
        self._start(base.privileged(), getattr(getattr(base, "town", None), "graph", None))

    def _start(self, st, graph) -> None:
        """Reset the per-episode state for the episode whose privileged state ``st`` is."""
        self._route = st.route
        self._curvature = route_curvature(st.route, self.config.curvature_window_m)
        cfg = self.config
        self._speed = SpeedController(st.vehicle, cfg.speed_kp_per_s, cfg.speed_ki_per_s2, cfg.integral_limit_m)
        self._junctions = route_junctions(st.route, graph) if (cfg.junction_gate and graph is not None) else []
        self._size = ego_size(st.vehicle)
        k = np.maximum(self._curvature, 1e-6)
        self._v_curve = np.maximum(np.sqrt(cfg.max_lateral_accel_m_s2 / k), cfg.min_curve_speed_kmh / 3.6)
        self._s_rear = 0.0
        self._standing_s = 0.0
        self._breaker_left_m = 0.0
        self.last = None
        self._last_state = None

    def _state(self, info: dict[str, Any] | None):
        """This step's privileged state: from the env given to ``reset``, else from ``info``."""
        if self._env is not None:
            st = self._env.privileged()
            if st.route is not self._route:  # the env was reset without telling us
                self._start(st, getattr(getattr(self._env, "town", None), "graph", None))
            return st
        if not isinstance(info, dict) or PRIVILEGED_KEY not in info:
            got = "no info" if info is None else f"an info without {PRIVILEGED_KEY!r}"
            raise RuntimeError(f"the expert needs its privileged inputs ({got}): call ExpertAgent.reset(env) after "
                               "env.reset(), or pass act(obs, info) the info of an env made with privileged_info=True")
        data = info[PRIVILEGED_KEY]
        st = state_from_info(data)
        episode = (data["episode"], route_key(data))
        if episode != self._episode:
            self._start(st, load_town(data["town"]).graph)
            self._episode = episode
        return st

    def act(self, obs: Any = None, info: dict[str, Any] | None = None) -> np.ndarray:
        """[steer, throttle, brake] for this step. ``obs`` is not looked at; ``info`` is read only when no
        env was given to ``reset`` (then it must hold ``info["privileged"]``)."""
        st = self._state(info)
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
        length, width = self._size
        obstacles = st.obstacles
        # The ego's swept footprint along the path it will drive, and straight along its heading.
        reach = max(cfg.sweep_min_m, v * cfg.heading_box_s)
        look = (cfg.lookahead_min_m, cfg.lookahead_gain_s, cfg.lookahead_max_m)
        sweeps = [rollout(route, rear, ego.yaw, self._s_rear, v, spec.wheelbase_m, spec.max_steer_rad, look, reach)]
        if v * cfg.heading_box_s > 0.5:
            ahead = np.linspace(0.0, v * cfg.heading_box_s, 8)
            sweeps.append((ego.position[:2] + ahead[:, None] * fwd[None, :], np.full(len(ahead), ego.yaw), ahead))
        sweep = NO_LIMIT
        for centres, yaws, dist in sweeps:
            times = arrival_times(dist, v, cfg.arrival_accel_m_s2, cruise)
            sweep = combine(sweep, sweep_limit(centres, yaws, dist, times, length, width, v, obstacles, cfg))

        # Deadlock breaker: standing a while for standing vehicles only (each waiting for the other), with
        # its own swept path clear, it creeps on for deadlock_creep_m.
        self._standing_s = self._standing_s + st.config.dt if v < cfg.standing_speed_m_s else 0.0
        if self._breaker_left_m > 0.0:
            self._breaker_left_m -= v * st.config.dt
        limit, reason = self._limits(route, s, v, cruise, length, width, obstacles)
        breaker = False
        if (self._breaker_left_m > 0.0 or self._standing_s >= cfg.deadlock_wait_s) and limit.speed_m_s < 0.5:
            moving = [o for o in obstacles if not self._may_wait_for_us(o, ego.yaw)]
            alt, alt_reason = self._limits(route, s, v, cruise, length, width, moving)
            if alt.speed_m_s > 0.5 and sweep.speed_m_s > 0.5:
                if self._breaker_left_m <= 0.0:
                    self._breaker_left_m = cfg.deadlock_creep_m
                breaker = True
                creep = ObstacleLimit(cfg.creep_speed_kmh / 3.6, 0.0, np.inf, None)
                limit, reason = combine(alt, creep), alt_reason
        if not breaker:
            self._breaker_left_m = 0.0
        if sweep.speed_m_s < limit.speed_m_s:
            reason = "sweep"
        ob = combine(limit, sweep)
        target = min(cruise, v_curve, ob.speed_m_s)
        need = ob.required_decel_m_s2 if ob.required_decel_m_s2 > cfg.comfort_decel_m_s2 else 0.0
        throttle, brake = self._speed.control(target, v, st.config.dt, min_decel=need)
        self.last = ExpertDecision(target, v_curve, ob.speed_m_s, ob.distance_m, ld, delta,
                                   reason if np.isfinite(ob.speed_m_s) else "", breaker, ob.blocker, need)
        self._last_state = st
        return np.array([steer, throttle, brake], dtype=np.float32)

    def plan(self, plan_config: PlanConfig | None = None) -> np.ndarray:
        """The trajectory the expert intends from this step's state (``vtg_gym.expert.plan``): [22, 3]
        (x right, y forward [m], v [m/s]) in the body frame. Call after ``act`` on the same step."""
        if self._last_state is None:
            raise RuntimeError("call ExpertAgent.act() on this step before plan()")
        return expert_plan(self, self._last_state, plan_config or PlanConfig())

    def _may_wait_for_us(self, ob: Obstacle, ego_yaw: float) -> bool:
        """A standing vehicle not going our way (not a queue ahead of us): it may be waiting for us."""
        cfg = self.config
        return (ob.kind == CollisionClass.VEHICLE and float(np.hypot(*ob.velocity)) < cfg.standing_speed_m_s
                and np.cos(ob.yaw - ego_yaw) < np.cos(np.radians(cfg.crossing_angle_deg)))

    def _limits(self, route, s: float, v: float, cruise: float, length: float, width: float,
                obstacles: list[Obstacle]) -> tuple[ObstacleLimit, str]:
        """The limit from the road users in the route's corridor, from yielding to vehicles whose way
        crosses the route, and from the junction gate; and which of them set it."""
        cfg = self.config
        ob = obstacle_limit(route, s, v, length, width, obstacles, cfg, v_cap_m_s=cruise)
        reason = "path" if np.isfinite(ob.speed_m_s) else ""
        centres, yaws, dist = route_poses(route, s, cfg.conflict_window_m)
        i0 = int(np.searchsorted(route.s, s))
        v_cap = np.minimum(self._v_curve[i0:i0 + len(dist)], cruise)
        yl = yield_limit(centres, yaws, dist, v_cap, v, length / 2, width / 2, obstacles, cfg)
        if yl.speed_m_s < ob.speed_m_s:
            reason = "yield"
        ob = combine(ob, yl)
        if self._junctions and obstacles:
            def crosses(other: Obstacle, span: JunctionSpan) -> bool:
                c, y, _ = route_poses(route, span.s_start - length / 2, span.s_end - span.s_start + length)
                hit = corridor_hits(np.asarray(other.path, float), other.width / 2 + cfg.conflict_margin_m,
                                    c, y, length / 2, width / 2)
                return bool(hit.any())

            gate = junction_gate(route, self._junctions, s + length / 2.0, obstacles, width, cfg.preview_m,
                                 crosses=crosses)
            if np.isfinite(gate):
                room = max(gate - cfg.stop_line_m, 0.0)
                need = v * v / (2.0 * room) if room > 0.1 else 0.0
                v_gate = float(np.sqrt(2.0 * cfg.comfort_decel_m_s2 * room))
                if v_gate < ob.speed_m_s:  # brake up to max_gate_decel_m_s2 to wait outside the junction
                    ob = ObstacleLimit(v_gate, max(ob.required_decel_m_s2, min(need, cfg.max_gate_decel_m_s2)), gate,
                                       None)
                    reason = "gate"
        return ob, reason
