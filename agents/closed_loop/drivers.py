"""Learned agents for the closed-loop benchmark, in the ``vtg_gym.agent.Agent`` interface.

* ``TrajectoryAgent``: a trajectory model (VTGNet or any model of ``agents.train``) plans 3 s ahead
  from the camera, the ego motion and the command; ``TrajectoryTracker`` (pure pursuit + PID, gains per
  vehicle) drives along the plan, steering along its path blended with the last few plans'
  (``PlanFusion``, ``plan_fusion_s``). One CNN pass per control step (rolling feature buffer).
* ``ControlAgent``: an end-to-end control model (CILRS, CILRS++) maps the image, the speed and the
  command to steer, throttle and brake directly.

They see only the observation (image, speed, command, odometry) and, at reset, the episode's
description (``vtg_gym.agent.EpisodeDescription``: the vehicle's public spec, whose wheelbase and
steering range the tracker needs, and the control period), never the route or the env.

    python -m vtg_gym.benchmark --agent vtgnet --agent-kwargs '{"checkpoint": "runs/vtgnet/best.pt"}'
    python -m vtg_gym.benchmark --agent cilrs --agent-kwargs '{"checkpoint": "runs/cilrs_pp/best.pt"}'
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from agents.brake.watch import BrakeWatch
from agents.closed_loop.plan_fusion import PlanFusion
from agents.closed_loop.plan_signals import PlanJump, PlanSigma
from agents.closed_loop.safe_stop import DECEL_M_S2, SafeStop
from agents.closed_loop.tracker import TrajectoryTracker, YawRate, gains_for, point_times
from agents.data.frames import to_model_frames
from agents.driving.build import PlannerOptions, build_planner, build_planner_beside
from agents.dataclass_cli import from_dict
from agents.hazard.watch import HazardWatch, HazardWatchOptions
from agents.registry import get as get_model
from agents.release import released
from agents.train.checkpoint import load_model
from vtg_gym.agent import EpisodeDescription, describe
from vtg_gym.routing.command import Command
from vtg_gym.vehicles.spec import CAR


#: The default ``plan_fusion_s`` [s]: on the 20-episode grid (seed 0) it reached the goal in 77 of 120
#: episodes against 66 without (16 better, 5 worse); 1.0 s lagged in the car's turns (67).
PLAN_FUSION_S = 0.3
#: How hard the vehicle brakes along the plan's path while the brake watch alarms [m/s^2] (the expert's
#: hardest planned braking, ``ExpertConfig.max_gate_decel_m_s2``).
BRAKE_WATCH_DECEL_M_S2 = 6.0
#: How long an alarm of the brake watch holds after its last alarming step [s]: a walker crossing a
#: 3.5 m lane at 1.4 m/s is in the path for about 2.5 s; the watch alarms only above 1 m/s.
BRAKE_WATCH_HOLD_S = 1.0


class TrajectoryAgent:
    """Drive by tracking a trajectory model's plan. ``last_plan`` (22 x (x right, y forward [m], v
    [m/s]) from the vehicle's centre), ``last_plan_sigma_m`` (each point's predicted standard
    deviation [m], or None), ``last_attention`` (the model's weights over its 12 past steps, or None)
    and ``last_uncertainty`` (their mean sigma, or None) describe the latest step; a recorded video
    draws the plan, its band and the attention (``vtg_gym.jobs.recording``).

    checkpoint: a trajectory model ('' = the released VTGNet). threads: torch threads.
    safe_stop_sigma_m: when > 0, a plan whose uncertainty exceeds it is not followed at speed: the
        vehicle brakes to a stop along it (at ``SAFE_STOP_DECEL_M_S2``) while the uncertainty stays
        above, and drives on when it falls below [m] (``agents.closed_loop.safe_stop``).
    safe_stop_spread_m: the same stop, while the spread of the plans of ``ensemble_checkpoints`` (or of
        ``mc_dropout_samples``) exceeds it: the model uncertainty rather than the data's [m] (0: off;
        without an ensemble or dropout samples: an error). With ``safe_stop_sigma_m`` too, either stops.
    safe_stop_max_hold_s: a safe-stop that has held the vehicle at rest this long lets go: the plan is
        driven until the uncertainty falls below the threshold again [s] (0: no limit).
    straight_history: windowed models only: feed straight driving at the current speed instead of the
        observed past motion (see ``agents.driving.planner.TrajectoryPlanner``).
    current_frame_only: windowed models only: the current frame's features in all 12 frame slots.
    fused: plan with VTGNet's fused inference copy (``agents.driving.fused_vtgnet``: the same plans up
        to float rounding, about half the time per step). None (the default): fused when the model is
        the full VTGNet, unfused for every other model; True: fused, or an error naming why not;
        False: the model's own forward (how the Table IV rows of stop 29 were driven).
    cautious_sigmas: the plan's speeds are lowered by this many of their own predicted standard
        deviations before they are tracked, ``max(v - k sigma_v, 0)``: where the model is unsure whether
        to stop (a plan that averages following and stopping) it slows more (0: off; models without
        uncertainty: an error).
    speed_checkpoint: a second trajectory model whose plan sets the speed: the tracker steers along
        this model's plan and follows the speeds and stops of the second's ('' = none: one model
        does both). Both plan at every step, each from its own frames and the same motion history
        (two CNN passes a step). ``cautious_sigmas`` and ``safe_stop_sigma_m`` then read the speed
        model's uncertainty; ``last_plan`` and the video stay this model's path.
    mc_dropout_samples: when >= 2, also draw this many plans with the frame encoders' feature dropout on
        at every step (``agents.driving.mc_dropout``: Monte Carlo dropout, the model's own uncertainty
        rather than the data's) and trace their spread as the signal ``mc_spread_m`` [m]; the plan
        driven is the usual one (dropout off), unfused (0: off). Windowed models only.
    ensemble_checkpoints: further trajectory models that plan beside this one at every step
        (``agents.driving.ensemble``: a deep ensemble's model uncertainty); their spread about the
        plans of all is traced as the signal ``ensemble_spread_m`` [m] (one more CNN pass a step per
        member; (): none). Not with ``mc_dropout_samples``.
    ensemble_drive: which plan of the ensemble is driven: "first" (this model's, so the driving is
        unchanged and the members only watch), "mean" (the members' mean plan, its uncertainty the
        mixture's: ``agents.driving.ensemble.mean_output``), "mean_path" (their mean path at this
        model's speeds) or "min_speed" (this model's path at each point's slowest speed of any member).
    plan_fusion_s: steer along a blend of this step's path and the earlier ones, each earlier plan's
        weight falling by 1/e per this many seconds (``agents.closed_loop.plan_fusion``: temporal
        ensembling in the world frame; the speeds stay the new plan's) [s] (0: off, the new plan; the
        default ``PLAN_FUSION_S``, measured in ``experiments/results/plan_fusion/``).
    tracker: overrides of the tracker's gains for every vehicle (``TrackerGains`` field -> value, e.g.
        ``{"profile_decel_min_m_s2": 1.0}``) on top of ``TRACKER_GAINS``; an unknown name is an error.
    brake_checkpoint: a brake watch (``agents.brake``: a classifier of "the expert brakes hard now" from
        the camera) beside the plan; while it alarms, the vehicle brakes along the plan's path at
        ``BRAKE_WATCH_DECEL_M_S2`` ('' = none).
    brake_threshold: the watch's alarm threshold, a probability (0: the checkpoint's own, chosen on its
        validation episodes).
    brake_hold_s: an alarm keeps braking (and holds the vehicle at rest) this long after the watch last
        alarmed [s] (``BRAKE_WATCH_HOLD_S``).
    hazard: the hazard watch (``agents.hazard``: a network that finds the walkers and vehicles in the
        camera image, and a rule that brakes while one stands in the plan's path nearer than the vehicle
        needs to stop), as ``HazardWatchOptions`` keys, e.g. ``{"checkpoint": "runs/hazard/best.pt"}``;
        while it alarms, the vehicle brakes along the plan's path at ``BRAKE_WATCH_DECEL_M_S2`` (None: off).
    """

    needs_camera = True
    SAFE_STOP_DECEL_M_S2 = DECEL_M_S2

    def __init__(self, checkpoint: str = "", threads: int = 1, safe_stop_sigma_m: float = 0.0,
                 release: str = "vtgnet", straight_history: bool = False, current_frame_only: bool = False,
                 fused: bool | None = None, tracker: dict[str, float] | None = None, cautious_sigmas: float = 0.0,
                 speed_checkpoint: str = "", mc_dropout_samples: int = 0, plan_fusion_s: float = PLAN_FUSION_S,
                 ensemble_checkpoints: Sequence[str] = (), ensemble_drive: str = "first",
                 safe_stop_spread_m: float = 0.0, safe_stop_max_hold_s: float = 0.0,
                 brake_checkpoint: str = "", brake_threshold: float = 0.0,
                 brake_hold_s: float = BRAKE_WATCH_HOLD_S, hazard: dict[str, Any] | None = None):
        self.hazard_watch = HazardWatch.load(from_dict(HazardWatchOptions, dict(hazard), what="hazard")) \
            if hazard is not None else None
        if brake_threshold and not brake_checkpoint:
            raise ValueError("brake_threshold sets the brake watch's threshold: pass brake_checkpoint too")
        self.brake_watch = BrakeWatch.load(brake_checkpoint, float(brake_threshold),
                                           float(brake_hold_s)) if brake_checkpoint else None
        self.brake_alarm = False
        self.safe_stop = SafeStop(float(safe_stop_sigma_m), float(safe_stop_spread_m), self.SAFE_STOP_DECEL_M_S2,
                                  float(safe_stop_max_hold_s))
        if not cautious_sigmas >= 0:
            raise ValueError(f"cautious_sigmas must be >= 0 (0: off), got {cautious_sigmas}")
        self.cautious_sigmas = float(cautious_sigmas)
        self.safe_stopping = False
        options = PlannerOptions(straight_history, current_frame_only, fused, int(mc_dropout_samples),
                                 ensemble_checkpoints, ensemble_drive)
        if self.safe_stop.spread_m and options.spread_signal is None:
            raise ValueError("safe_stop_spread_m reads the spread of several plans: pass ensemble_checkpoints "
                             "or mc_dropout_samples too")
        self.plan_fusion_s = PlanFusion.check_time_constant(plan_fusion_s, "plan_fusion_s")  # here, not at reset
        self.tracker_overrides = dict(tracker or {})
        gains_for(CAR, self.tracker_overrides)  # a bad name fails here, not at the first reset
        torch.set_num_threads(int(threads))
        built = build_planner(checkpoint or str(released(release)), options)
        self.planner, self.model, self.model_name, self.fused = built.planner, built.model, built.model_name, built.fused
        self.spread_signal = options.spread_signal  # the traced spread's name, or None
        self.speed_planner = None
        self.speed_model_name = None
        if speed_checkpoint:
            self.speed_planner, self.speed_model_name = build_planner_beside(speed_checkpoint, options)
        self.tracker: TrajectoryTracker | None = None
        self.last_plan: np.ndarray | None = None
        self.last_plan_sigma_m: np.ndarray | None = None
        self.last_attention: np.ndarray | None = None
        self.last_uncertainty: float | None = None
        self.last_lateral_sigma_m: float | None = None
        self.last_speed_sigma_m_s: float | None = None
        self.plan_jump = PlanJump()
        self.last_plan_jump_m: float | None = None
        self.last_speed_plan: np.ndarray | None = None
        self.last_action: np.ndarray | None = None

    def reset(self, episode: EpisodeDescription | Any) -> None:
        """Start an episode: the tracker for ``episode``'s vehicle and control period (the older call,
        ``reset(env)``, is accepted too); the planner forgets its history."""
        desc = describe(episode)
        self.tracker = TrajectoryTracker(desc.vehicle, gains_for(desc.vehicle, self.tracker_overrides), dt_s=desc.dt_s)
        self.fusion = PlanFusion(self.plan_fusion_s, desc.dt_s, self.tracker.gains.plan_origin_m)
        self.yaw_rate = YawRate(desc.dt_s)
        self.planner.reset()
        self.safe_stop.reset()
        if self.brake_watch is not None:
            self.brake_watch.reset()
        if self.hazard_watch is not None:
            self.hazard_watch.reset(desc)
        if self.speed_planner is not None:
            self.speed_planner.reset()
        self.plan_jump.reset()

    def act(self, obs: dict[str, Any], info: dict[str, Any]) -> np.ndarray:
        if self.tracker is None:
            raise RuntimeError("call reset(episode) before act()")
        x, y, yaw = (float(v) for v in obs["odometry"])
        speed = float(np.asarray(obs["speed"]).reshape(-1)[0])
        out = self.planner.step(obs["image"], x, y, yaw, speed, int(obs["command"]))
        plan = out.trajectory[0].double().numpy()
        self.last_plan = plan
        if out.attention is not None:
            self.last_attention = out.attention[0].double().numpy()  # over the 12 past steps, for videos
        sigma = None if out.log_var is None else PlanSigma.from_log_var(out.log_var)
        if sigma is not None:
            self.last_plan_sigma_m = sigma.per_point_m  # for the video overlay
            self.last_uncertainty, self.last_lateral_sigma_m = sigma.mean_m, sigma.lateral_m
            self.last_speed_sigma_m_s = sigma.speed_m_s
        self.last_plan_jump_m = self.plan_jump.update(plan[:, :2], x, y, yaw)
        speed_out, speed_name, speed_sigma = out, self.model_name, sigma
        if self.speed_planner is not None:
            speed_out = self.speed_planner.step(obs["image"], x, y, yaw, speed, int(obs["command"]))
            speed_name = self.speed_model_name
            speed_sigma = None if speed_out.log_var is None else PlanSigma.from_log_var(speed_out.log_var)
        self.last_speed_plan = speed_out.trajectory[0].double().numpy()  # as the network gave it
        speed_plan = self.last_speed_plan.copy()
        if self.cautious_sigmas:
            if speed_sigma is None:
                raise ValueError(f"cautious_sigmas needs a model that predicts its uncertainty; {speed_name!r} does not")
            speed_plan[:, 2] = np.maximum(speed_plan[:, 2] - self.cautious_sigmas * speed_sigma.speed_per_point_m_s, 0.0)
        uncertainty = None if speed_sigma is None else speed_sigma.mean_m
        spread = self.planner.last_spread_m if self.spread_signal else None
        self.safe_stopping = self.safe_stop.update(uncertainty, spread, speed, self.tracker.dt_s)
        if self.safe_stopping:  # the plan's path, at speeds that brake to a stop along it
            speed_plan[:, 2] = self.safe_stop.speeds(speed, len(speed_plan))
        if self.brake_watch is not None:
            p = self.brake_watch.update(obs["image"], speed, int(obs["command"]))
            self.brake_alarm = self.brake_watch.alarm(p, speed, self.tracker.dt_s)
        if self.hazard_watch is not None:
            self.hazard_watch.update(obs["image"], plan[:, :2], speed, self.tracker.dt_s)
        if self.brake_alarm or (self.hazard_watch is not None and self.hazard_watch.last_alarm):
            braking = np.maximum(speed - BRAKE_WATCH_DECEL_M_S2 * point_times(len(speed_plan)), 0.0)
            speed_plan[:, 2] = np.minimum(speed_plan[:, 2], braking)  # the plan's path, braking hard along it
        turning = int(obs["command"]) in (Command.LEFT, Command.RIGHT)
        path = self.fusion.update(plan, x, y, yaw)
        self.last_action = self.tracker.act(path, speed, self.yaw_rate.update(yaw), speed_plan=speed_plan,
                                            turning=turning)
        return self.last_action

    def signals(self) -> dict[str, float | None]:
        """What the benchmark traces per step: the plan's uncertainty [m] (``sigma_m``: mean sigma of
        x and y over all 22 points; ``sigma_lat_m``: of x over the first 1.5 s; ``sigma_v_m_s``: the
        speed's mean sigma over all 22 points [m/s]; with
        ``mc_dropout_samples``, ``mc_spread_m``: the spread of the dropout plans; with
        ``ensemble_checkpoints``, ``ensemble_spread_m``: that of the ensemble's plans; with
        ``brake_checkpoint``, ``brake_p``: the brake watch's probability, and ``brake_alarm``: whether
        it brakes; with ``hazard``, ``hazard_m``: the nearest road user in the plan's corridor ahead of
        the front [m], and ``hazard_alarm``: whether the hazard watch brakes), how far the plan
        moved since the last step (``plan_jump_m``, ``agents.closed_loop.plan_signals``) and whether
        it safe-stops, and what the plan asks of the speed: its slowest point (``plan_min_speed_m_s``,
        the plan as the network gave it; the speed model's with ``speed_checkpoint``) and the brake the
        tracker applies (``brake``, 0..1), so a collision can be told apart into "the plan never
        slowed" and "it slowed, the vehicle did not in time"."""
        plan, action = self.last_speed_plan, self.last_action
        out = {"sigma_m": self.last_uncertainty, "sigma_lat_m": self.last_lateral_sigma_m,
               "sigma_v_m_s": self.last_speed_sigma_m_s,
               "plan_jump_m": self.last_plan_jump_m, "safe_stop": float(self.safe_stopping),
               "plan_min_speed_m_s": None if plan is None else float(plan[:, 2].min()),
               "brake": None if action is None else float(action[2])}
        if self.spread_signal:
            out[self.spread_signal] = self.planner.last_spread_m
        if self.brake_watch is not None:
            out["brake_p"], out["brake_alarm"] = self.brake_watch.last_p, float(self.brake_alarm)
        if self.hazard_watch is not None:
            out["hazard_m"], out["hazard_alarm"] = self.hazard_watch.last_distance_m, float(self.hazard_watch.last_alarm)
        return out


class ControlAgent:
    """Drive with an end-to-end control model (CILRS / CILRS++).

    The model's brake passes through the rule of the CILRS authors' driving agent (coiltraine's
    ``CoILAgent``): a brake below ``BRAKE_DEADBAND`` is no brake, and no brake while the throttle is
    larger. A regression head never outputs exactly 0, and in this simulator (as in CARLA) any
    brake wins over throttle: a brake of 0.0003 holds the car at rest for good.
    """

    needs_camera = True
    BRAKE_DEADBAND = 0.05

    def __init__(self, checkpoint: str = "", threads: int = 1, release: str = "cilrs"):
        torch.set_num_threads(int(threads))
        checkpoint = checkpoint or str(released(release))
        self.model, doc = load_model(checkpoint)
        self.model_name = doc["model"]["name"]
        if get_model(self.model_name).task != "control":
            raise ValueError(f"{checkpoint} holds trajectory model {self.model_name!r} (use --agent vtgnet)")
        cfg = self.model.config
        self.size = (cfg.input_height, cfg.input_width)

    def reset(self, episode: EpisodeDescription | Any) -> None:
        """Nothing to set up: the model maps each frame to controls by itself."""

    @torch.no_grad()
    def act(self, obs: dict[str, Any], info: dict[str, Any]) -> np.ndarray:
        frame = to_model_frames(np.asarray(obs["image"])[None], *self.size)
        speed = torch.tensor([float(np.asarray(obs["speed"]).reshape(-1)[0])])
        out = self.model(frame, speed, torch.tensor([int(obs["command"])]))
        steer, throttle, brake = (float(v) for v in out.action[0])
        if brake < self.BRAKE_DEADBAND or throttle > brake:
            brake = 0.0
        return np.array([steer, throttle, brake], np.float32)


def frame_planner_agent(checkpoint: str = "", threads: int = 1) -> TrajectoryAgent:
    """``--agent frame_planner``: a TrajectoryAgent whose default checkpoint is the released frame
    planner (one frame, the speed and the command -> the expert's plan; no uncertainty)."""
    return TrajectoryAgent(checkpoint, threads, release="frame_planner")


def vtgnet_hazard_agent(hazard: dict[str, Any] | None = None, **kwargs: Any) -> TrajectoryAgent:
    """``--agent vtgnet_hazard``: the released VTGNet with the hazard watch beside its plan (the released
    hazard network and ``HazardWatchOptions``' defaults; ``hazard`` overrides them). Any other keyword is
    ``TrajectoryAgent``'s."""
    return TrajectoryAgent(hazard=dict(hazard or {}), **kwargs)


def cilrs_pp_agent(checkpoint: str = "", threads: int = 1) -> ControlAgent:
    """``--agent cilrs_pp``: a ControlAgent whose default checkpoint is the released CILRS++."""
    return ControlAgent(checkpoint, threads, release="cilrs_pp")
