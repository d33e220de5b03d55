"""A synthetic driving fixture in the ``vtg_gym.dataset`` format, for tests and ``--fast`` runs.

Each episode is a car on a random route of straights and 90-degree arcs (left and right), driven by a
pure-pursuit and speed-tracking expert, with steering perturbations in AddNoise's manner (its own box
pulses; the applied ``action`` includes them, ``expert_action`` does not), speed changes (slower in
turns, stops for an obstacle on the road) and the command set about 12 m before each turn until its
end. Images are rendered from the
true camera pose: a ground plane with the road band around the route (edge lines, a dashed centre
line, cross-stripes that move with speed), the obstacle as a red box, and one of five weathers
(colours, fog, rain streaks). What lies ahead on the route is what the image shows, so a model can
learn the future from it (and overfit a tiny fixture). Everything is drawn from ``seed``.

    python -m agents.data.synthetic --out data/fixture --episodes 10 --steps 300
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vtg_gym.geometry import from_body_frame, pure_pursuit, to_body_frame
from vtg_gym.vehicles.spec import CAR
from vtg_gym.weather.presets import PAPER_WEATHERS

#: The product's own facts: the paper's five weathers, the car's wheelbase and steering limit, and the
#: env's steering sign (positive steers left), so the fixture's actions mean what the env's do.
WEATHERS = tuple(PAPER_WEATHERS)
LANE_WIDTH = 3.5
WHEELBASE = CAR.wheelbase_m
MAX_STEER_RAD = CAR.max_steer_rad


@dataclass(frozen=True)
class _Palette:
    sky: tuple[float, float, float]
    ground: tuple[float, float, float]
    road: tuple[float, float, float]
    line: tuple[float, float, float]
    fog_m: float       # fog e-folding distance [m] (large: clear)
    rain: float        # rain streak density 0..1


_PALETTES = {
    "clear_day": _Palette((135, 190, 235), (86, 140, 70), (95, 95, 100), (235, 235, 225), 400.0, 0.0),
    "clear_sunset": _Palette((240, 150, 90), (110, 100, 60), (90, 75, 80), (240, 200, 160), 250.0, 0.0),
    "foggy_day": _Palette((200, 200, 205), (140, 150, 140), (130, 130, 135), (220, 220, 220), 25.0, 0.0),
    "rainy_day": _Palette((110, 115, 125), (60, 85, 55), (60, 62, 70), (200, 200, 200), 90.0, 0.5),
    "rainy_sunset": _Palette((150, 95, 80), (70, 60, 45), (55, 48, 55), (210, 170, 140), 70.0, 0.5),
}


@dataclass
class SyntheticConfig:
    """What the fixture holds."""

    out: str
    """Dataset directory to write (created if missing)."""
    episodes: int = 10
    """Number of episodes."""
    steps: int = 300
    """Control steps per episode (at 15 Hz)."""
    height: int = 44
    """Camera image height [px]."""
    width: int = 100
    """Camera image width [px]."""
    fov_deg: float = 90.0
    """Horizontal field of view [deg]."""
    mount_forward_m: float = 1.5
    """Camera position ahead of the vehicle's reference point [m]."""
    mount_height_m: float = 1.4
    """Camera height above the ground [m]."""
    pitch_deg: float = -8.0
    """Camera pitch [deg], negative looks down."""
    noise: bool = True
    """Add steering perturbations in AddNoise's manner, drawn by the fixture itself (a box of 0.25-0.6
    for 0.2-1.0 s, every noise_period_s, the first after 1 s to one period): not ``NoiseConfig``'s
    triangle, so a fixture's noise is not the env's."""
    noise_period_s: float = 6.0
    """Seconds between perturbation starts."""
    stop_probability: float = 0.35
    """Chance that a straight segment holds an obstacle the car stops for."""
    seed: int = 0
    """Seed of every random choice; episode i uses seed + i."""

    def __post_init__(self) -> None:
        if self.episodes < 1 or self.steps < 60:
            raise ValueError(f"need episodes >= 1 and steps >= 60, got {self.episodes}, {self.steps}")
        if self.height < 16 or self.width < 16:
            raise ValueError(f"image must be at least 16x16, got {self.height}x{self.width}")


@dataclass
class _Route:
    points: np.ndarray     # [N,2] world, 0.5 m apart
    tangents: np.ndarray   # [N,2] unit
    arc: np.ndarray        # [N] arc length [m]
    command: np.ndarray    # [N] int8
    v_target: np.ndarray   # [N] speed target before braking constraints [m/s]
    obstacles: list[float]  # arc positions of obstacles [m]


def _build_route(rng: np.random.Generator, min_length: float, stop_probability: float) -> _Route:
    ds = 0.5
    pts = [np.zeros(2)]
    heading = rng.uniform(-math.pi, math.pi)
    cmds: list[int] = []
    vts: list[float] = []
    obstacles: list[float] = []
    length = 0.0
    first = True
    while length < min_length:
        straight = rng.uniform(30.0, 60.0) if not first else rng.uniform(40.0, 70.0)
        v = rng.uniform(8.0, 11.0)
        n = int(straight / ds)
        if not first and rng.random() < stop_probability:
            obstacles.append(length + rng.uniform(0.55, 0.9) * straight)
        for _ in range(n):
            pts.append(pts[-1] + ds * np.array([math.cos(heading), math.sin(heading)]))
            cmds.append(2)
            vts.append(v)
        length += n * ds
        first = False
        turn = int(rng.integers(0, 2))  # 0 left, 1 right
        radius = rng.uniform(9.0, 15.0)
        n = int(0.5 * math.pi * radius / ds)
        dpsi = (1 if turn == 0 else -1) * (0.5 * math.pi) / n
        v_turn = rng.uniform(4.5, 6.0)
        start = len(cmds)
        for _ in range(n):
            heading += dpsi
            pts.append(pts[-1] + ds * np.array([math.cos(heading), math.sin(heading)]))
            cmds.append(turn)
            vts.append(v_turn)
        lead = int(12.0 / ds)  # the command switches about 12 m before the turn
        for i in range(max(0, start - lead), start):
            cmds[i] = turn
        length += n * ds
    points = np.asarray(pts[1:])
    d = np.gradient(points, axis=0)
    tangents = d / np.linalg.norm(d, axis=1, keepdims=True)
    arc = np.arange(len(points)) * ds
    return _Route(points, tangents, arc, np.asarray(cmds, np.int8), np.asarray(vts), obstacles)


class _Camera:
    """Pinhole camera on the vehicle: ground-plane rays precomputed in the body frame."""

    def __init__(self, cfg: SyntheticConfig):
        h, w = cfg.height, cfg.width
        self.h, self.w = h, w
        fx = (w / 2) / math.tan(math.radians(cfg.fov_deg) / 2)
        u, v = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
        xc, yc = (u - w / 2) / fx, (v - h / 2) / fx
        th = math.radians(cfg.pitch_deg)
        # camera axes in the body frame (right, forward, up): x right; down = (0, sin, -cos); f = (0, cos, sin)
        ray_r = xc
        ray_f = yc * math.sin(th) + math.cos(th)
        ray_u = -yc * math.cos(th) + math.sin(th)
        ground = ray_u < -1e-3
        s = np.where(ground, cfg.mount_height_m / np.maximum(-ray_u, 1e-3), np.inf)
        self.ground = ground & (s * np.hypot(ray_r, ray_f) < 80.0)
        self.body = np.stack([s * ray_r, cfg.mount_forward_m + s * ray_f], axis=-1)   # [h,w,2]
        self.dist = np.hypot(self.body[..., 0], self.body[..., 1] - cfg.mount_forward_m)
        self.fx, self.th, self.cfg = fx, th, cfg

    def project(self, right: float, forward: float, up: float) -> tuple[float, float] | None:
        """Pixel (u, v) of a body-frame point, or None behind the camera."""
        r, f, z = right, forward - self.cfg.mount_forward_m, up - self.cfg.mount_height_m
        zc = f * math.cos(self.th) + z * math.sin(self.th)
        yc = f * math.sin(self.th) - z * math.cos(self.th)
        if zc <= 0.3:
            return None
        return self.fx * r / zc + self.w / 2, self.fx * yc / zc + self.h / 2


def _render(cam: _Camera, route: _Route, pose: tuple[float, float, float], progress: int,
            obstacle: float | None, pal: _Palette, rng: np.random.Generator) -> np.ndarray:
    x, y, yaw = pose
    img = np.empty((cam.h, cam.w, 3), np.float32)
    img[:] = pal.sky
    lo = max(0, progress - 20)
    hi = min(len(route.points), progress + 200)
    sl = slice(lo, hi, 3)  # route points 1.5 m apart; the projection on the tangent refines
    pts, tan, arc = route.points[sl], route.tangents[sl], route.arc[sl]
    gmask = cam.ground
    world = from_body_frame(cam.body[gmask], np.array([x, y]), yaw)                # [P,2]
    d2 = (pts ** 2).sum(1)[None, :] - 2.0 * world @ pts.T                         # [P,S] + const
    near = d2.argmin(axis=1)
    rel = world - pts[near]
    lat = tan[near, 0] * rel[:, 1] - tan[near, 1] * rel[:, 0]                      # left positive
    along = arc[near] + (rel * tan[near]).sum(-1)
    col = np.empty((world.shape[0], 3), np.float32)
    col[:] = pal.ground
    on_road = (lat > -LANE_WIDTH / 2) & (lat < 1.5 * LANE_WIDTH)
    shade = np.where((np.floor(along / 2.5) % 2) == 0, 1.0, 0.88)[:, None]
    col[on_road] = (np.asarray(pal.road) * shade[on_road])
    edge = on_road & ((np.abs(lat + LANE_WIDTH / 2) < 0.18) | (np.abs(lat - 1.5 * LANE_WIDTH) < 0.18))
    centre = on_road & (np.abs(lat - LANE_WIDTH / 2) < 0.12) & ((along % 4.0) < 2.0)
    col[edge | centre] = pal.line
    # fog by distance
    fog = np.exp(-cam.dist[gmask] / pal.fog_m)[:, None]
    col = col * fog + np.asarray(pal.sky) * (1 - fog)
    img[gmask] = col
    if obstacle is not None:
        k = int(np.searchsorted(route.arc, obstacle))
        k = min(k, len(route.points) - 1)
        centre_b = to_body_frame(route.points[k], np.array([x, y]), yaw)
        a = cam.project(centre_b[0] - 0.9, centre_b[1], 0.0)
        b = cam.project(centre_b[0] + 0.9, centre_b[1], 1.6)
        if a is not None and b is not None:
            u0, u1 = sorted((int(a[0]), int(math.ceil(b[0]))))
            v0, v1 = sorted((int(b[1]), int(math.ceil(a[1]))))
            u0, u1 = max(u0, 0), min(u1, cam.w)
            v0, v1 = max(v0, 0), min(v1, cam.h)
            if u1 > u0 and v1 > v0:
                f = math.exp(-math.hypot(*centre_b) / pal.fog_m)
                img[v0:v1, u0:u1] = np.asarray((200, 30, 30)) * f + np.asarray(pal.sky) * (1 - f)
    if pal.rain > 0:
        streaks = rng.random((cam.h, cam.w)) < 0.04 * pal.rain
        img[streaks] = img[streaks] * 0.5 + 110
    img += rng.normal(0.0, 3.0, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def simulate_episode(cfg: SyntheticConfig, episode: int) -> tuple[dict[str, np.ndarray], dict]:
    """Steps and attributes of episode ``episode`` (seeded by cfg.seed + episode)."""
    rng = np.random.default_rng(cfg.seed + episode)
    dt = 1.0 / 15.0
    route = _build_route(rng, 12.0 * cfg.steps * dt + 120.0, cfg.stop_probability)
    weather = WEATHERS[(cfg.seed + episode) % len(WEATHERS)]
    pal = _PALETTES[weather]
    cam = _Camera(cfg)
    x, y = route.points[0]
    yaw = math.atan2(route.tangents[0, 1], route.tangents[0, 0])
    v = rng.uniform(3.0, 8.0)
    progress = 0
    obstacles = list(route.obstacles)
    stopped_for = 0.0
    next_noise = rng.uniform(1.0, cfg.noise_period_s)
    noise_end, noise_val = -1.0, 0.0
    rec: dict[str, list] = {k: [] for k in ("image", "position", "yaw", "speed", "command", "action",
                                             "expert_action", "noise", "lane_offset", "heading_error",
                                             "route_completion", "time")}
    for step in range(cfg.steps):
        t = step * dt
        window = slice(progress, min(progress + 60, len(route.points)))
        d2 = ((route.points[window] - (x, y)) ** 2).sum(1)
        progress += int(d2.argmin())
        s_now = route.arc[progress]
        obstacle = next((o for o in obstacles if o > s_now - 1.0), None)
        visible = obstacle if obstacle is not None and obstacle - s_now < 45.0 else None
        # expert: pure pursuit on the route centre
        look = float(np.clip(0.6 * v + 4.0, 5.0, 12.0))
        k = min(int(np.searchsorted(route.arc, s_now + look)), len(route.points) - 1)
        target = to_body_frame(route.points[k], np.array([x, y]), yaw)
        alpha = math.atan2(-target[0], max(target[1], 1e-3))           # to the left positive, as the env
        delta = pure_pursuit(alpha, look, WHEELBASE)
        steer = float(np.clip(delta / MAX_STEER_RAD, -1, 1))
        # expert: target speed with braking for turns and obstacles ahead
        ahead = slice(progress, min(progress + 120, len(route.points)))
        dist = route.arc[ahead] - s_now
        v_t = float(np.min(np.sqrt(route.v_target[ahead] ** 2 + 2 * 2.0 * np.maximum(dist - 3, 0))))
        if obstacle is not None:
            gap = obstacle - s_now - 7.0
            v_t = min(v_t, math.sqrt(2 * 2.5 * max(gap, 0.0)))
            if gap < 1.5 and v < 0.3:
                stopped_for += dt
                if stopped_for > 1.5:
                    obstacles.remove(obstacle)
                    stopped_for = 0.0
        a_cmd = 1.5 * (v_t - v)
        throttle = float(np.clip(a_cmd / 3.0, 0, 1))
        brake = float(np.clip(-a_cmd / 6.0, 0, 1))
        expert = (steer, throttle, brake)
        # AddNoise
        if cfg.noise and t >= next_noise:
            noise_end = t + rng.uniform(0.2, 1.0)
            noise_val = float(rng.choice([-1, 1]) * rng.uniform(0.25, 0.6))
            next_noise += cfg.noise_period_s
        noisy = cfg.noise and t < noise_end
        applied = (float(np.clip(steer + (noise_val if noisy else 0.0), -1, 1)), throttle, brake)
        rel = np.array([x, y]) - route.points[progress]
        tan = route.tangents[progress]
        rec["image"].append(_render(cam, route, (x, y, yaw), progress, visible, pal, rng))
        rec["position"].append((x, y, 0.0))
        rec["yaw"].append(yaw)
        rec["speed"].append(v)
        rec["command"].append(route.command[progress])
        rec["action"].append(applied)
        rec["expert_action"].append(expert)
        rec["noise"].append(noisy)
        rec["lane_offset"].append(tan[0] * rel[1] - tan[1] * rel[0])
        rec["heading_error"].append((yaw - math.atan2(tan[1], tan[0]) + math.pi) % (2 * math.pi) - math.pi)
        rec["route_completion"].append(s_now / route.arc[-1])
        rec["time"].append(t)
        # kinematic bicycle: positive steer turns left (yaw increases), as in the env
        acc = 3.0 * applied[1] - 6.0 * applied[2]
        v = max(0.0, v + acc * dt)
        yaw += v / WHEELBASE * math.tan(applied[0] * MAX_STEER_RAD) * dt
        x += v * math.cos(yaw) * dt
        y += v * math.sin(yaw) * dt
    steps = {k: np.asarray(val) for k, val in rec.items()}
    n = cfg.steps
    steps["expert_plan"] = _plans(steps, dt)
    steps["collision"] = np.zeros(n, np.int8)
    steps["reward"] = np.zeros(n, np.float32)
    attrs = {
        "seed": cfg.seed + episode, "town": "Synthetic", "vehicle": "car", "weather": weather,
        "traffic": "empty", "noise": cfg.noise, "outcome": "success", "dt": dt,
        "route_length": float(route.arc[-1]),
        "camera": {"height": cfg.height, "width": cfg.width, "fov_deg": cfg.fov_deg,
                   "mount_forward_m": cfg.mount_forward_m, "mount_height_m": cfg.mount_height_m,
                   "pitch_deg": cfg.pitch_deg},
    }
    return steps, attrs


def _plans(steps: dict[str, np.ndarray], dt: float) -> np.ndarray:
    """A stand-in for the expert's plan (``expert_plan``): the future this episode drives, continued
    at constant velocity past its end (the fixture has no expert to ask from perturbed states)."""
    from agents.data.windows import episode_windows
    from agents.trajectory.spec import FUTURE_OFFSETS

    pos, yaw, speed = steps["position"], steps["yaw"], steps["speed"]
    k = np.arange(1, FUTURE_OFFSETS[-1] + 1)
    heading = np.stack([np.cos(yaw[-1]), np.sin(yaw[-1])])
    tail = pos[-1, :2] + (speed[-1] * dt * k)[:, None] * heading[None, :]
    pos_x = np.concatenate([pos[:, :2], tail])
    yaw_x = np.concatenate([yaw, np.full(len(k), yaw[-1])])
    speed_x = np.concatenate([speed, np.full(len(k), speed[-1])])
    w = episode_windows(np.hstack([pos_x, np.zeros((len(pos_x), 1))]), yaw_x, speed_x, np.zeros(len(pos_x), bool))
    return w.future[: len(pos)].astype(np.float32)


def write_fixture(cfg: SyntheticConfig) -> str:
    """Write the fixture dataset; returns its path. Episodes already on disk are kept (resumable)."""
    from vtg_gym.dataset import create, episode_ids, write_episode

    root = create(cfg.out, meta={"source": "agents.data.synthetic", "config": {
        k: getattr(cfg, k) for k in cfg.__dataclass_fields__ if k != "out"}})
    done = set(episode_ids(root))
    for i in range(cfg.episodes):
        if i not in done:
            steps, attrs = simulate_episode(cfg, i)
            write_episode(root, i, steps, attrs)
    return str(root)


def main(argv: list[str] | None = None) -> None:
    from agents.dataclass_cli import parse

    cfg = parse(SyntheticConfig, argv, prog="python -m agents.data.synthetic")
    path = write_fixture(cfg)
    print(f"wrote {cfg.episodes} synthetic episodes to {path}")


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
