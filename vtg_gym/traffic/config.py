"""Typed, documented settings of the dynamic traffic (SI units throughout).

``traffic_density`` (0..1, the env option) scales the numbers of agents linearly::

    vehicles    = round(density * vehicles_per_km    * road_km)
    pedestrians = round(density * pedestrians_per_km * road_km)

where ``road_km`` is the total length of the town's (two-way) roads between junction centres. With the
defaults, density 1.0 gives 25 vehicles and 40 pedestrians per km of road:

=========  =======  ==================  ==================
town       road km  density 0.5 (env)   density 1.0
=========  =======  ==================  ==================
Town01     1.79     22 veh, 36 ped      45 veh, 72 ped
Town02     1.16     14 veh, 23 ped      29 veh, 46 ped
=========  =======  ==================  ==================

Pedestrians stepping out in front of the ego ("stopping for pedestrians") are attempted at
``PedestrianBehaviour.ego_crossings_per_min * density`` per minute of the ego driving (3/min at the
default density); how many happen depends on the road layout ahead (they need a straight stretch of
road long enough for the ego's stopping distance) and on the traffic: ``python
experiments/bench_traffic.py --crossings 5 --densities 0.5`` measures it (about 1.2/min in Town01 and
0.7/min in the shorter blocks of Town02, with the demo driver at up to 40 km/h).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from vtg_gym.town.markings import CROSSWALK_DISTANCE_M


@dataclass(frozen=True)
class VehicleBehaviour:
    """Car following (the Intelligent Driver Model) and lane speeds of the traffic vehicles.

    desired_speed_m_s: (min, max) of each vehicle's free-road speed, drawn per vehicle per episode [m/s].
    max_accel_m_s2: IDM maximum acceleration a [m/s^2].
    comfort_decel_m_s2: IDM comfortable deceleration b [m/s^2]; also plans the slowing for turns.
    max_decel_m_s2: the hardest braking a vehicle ever does [m/s^2].
    time_headway_s: IDM desired time gap T [s].
    min_gap_m: IDM standstill gap s0 [m], bumper to bumper (plus ``lateral_margin_m``, see below).
    delta: IDM acceleration exponent.
    lateral_margin_m: how far beside a vehicle's own body an object still counts as in its path [m].
    lookahead_m: how far ahead of its front a vehicle looks for leaders [m].
    lookahead_step_m: spacing of the path samples that the leader search tests [m].
    turn_lateral_accel_m_s2: the speed on a curved connector is sqrt(this * radius) [m/s^2].
    request_distance_m: a vehicle asks for its junction connector this far (plus its braking
        distance) before the stop line [m].
    stop_line_margin_m: where a vehicle without a grant stops, before the end of its lane [m].
    crossing_clearance_m: where a vehicle stops before a crossing that a pedestrian is using [m].
    exit_room_m: a connector is granted only if its exit lane has this much room beyond the
        vehicle's length (no blocking of the junction) [m].
    """

    desired_speed_m_s: tuple[float, float] = (7.0, 11.5)
    max_accel_m_s2: float = 1.5
    comfort_decel_m_s2: float = 2.5
    max_decel_m_s2: float = 8.0
    time_headway_s: float = 1.2
    min_gap_m: float = 1.5
    delta: float = 4.0
    lateral_margin_m: float = 0.35
    lookahead_m: float = 45.0
    lookahead_step_m: float = 1.5
    turn_lateral_accel_m_s2: float = 2.0
    request_distance_m: float = 10.0
    stop_line_margin_m: float = 0.5
    crossing_clearance_m: float = 2.0
    exit_room_m: float = 9.0


@dataclass(frozen=True)
class PedestrianBehaviour:
    """Walking and crossing.

    walk_speed_m_s: (min, max) walking speed, drawn per pedestrian per episode [m/s].
    walk_offsets_m: distances from the kerb of the two walking lines of every sidewalk [m]; they
        pass between the lamps (0.6 m), the trees (1.5 m) and the poles (2.65 m). People on the
        first line walk with the road on their right, on the second with the road on their left.
    kerb_wait_offset_m: where a crossing pedestrian waits, inside the sidewalk from the kerb [m].
    min_spacing_m: the gap a walker keeps to the one ahead on its line [m].
    crosswalk_distance_m: the crossing of each junction arm is this far from the junction centre [m]
        (just past the kerb corner, clear of the vehicles waiting at the stop line; the painted
        zebras are at ``vtg_gym.town.markings.CROSSWALK_DISTANCE_M``, this default).
    junction_cross_probability: chance that a walker reaching a crosswalk crosses there.
    midblock_per_min: rate of spontaneous mid-block crossings per walker per minute.
    midblock_end_clearance_m: mid-block crossings stay this far from the crosswalks [m].
    ego_crossings_per_min: at density 1, the rate of attempts to send a walker out in front of the
        moving ego vehicle [1/min of driving]; an attempt waits up to ``ego_crossing_patience_s`` for
        a walker on the ego's road ahead of it, between the ego's stopping distance (plus the way the
        ego covers while the walker goes to the kerb) and ``ego_crossing_window_m`` beyond.
    ego_crossing_patience_s: see above [s].
    ego_crossing_window_m: see above [m].
    ego_step_out_window_m: the walker waiting at the kerb steps out when the ego's front is at most
        this much farther than where the ego will be when the walker reaches its path, and never
        closer than the ego's stopping distance [m].
    ego_min_speed_m_s: no ego-targeted crossings while the ego is slower than this [m/s].
    wait_timeout_s: a pedestrian who cannot cross for this long gives up and walks on [s].
    """

    walk_speed_m_s: tuple[float, float] = (1.0, 1.6)
    walk_offsets_m: tuple[float, float] = (1.0, 2.05)
    kerb_wait_offset_m: float = 0.4
    min_spacing_m: float = 0.9
    crosswalk_distance_m: float = CROSSWALK_DISTANCE_M
    junction_cross_probability: float = 0.25
    midblock_per_min: float = 0.12
    midblock_end_clearance_m: float = 2.0
    ego_crossings_per_min: float = 6.0
    ego_crossing_patience_s: float = 30.0
    ego_crossing_window_m: float = 60.0
    ego_step_out_window_m: float = 10.0
    ego_min_speed_m_s: float = 2.0
    wait_timeout_s: float = 20.0


@dataclass(frozen=True)
class CrossingSafety:
    """When a pedestrian may step onto the road: only if every vehicle that would reach the crossing
    can still stop before it, or is past it.

    traffic_decel_m_s2: the braking a traffic vehicle is assumed to manage [m/s^2].
    ego_decel_m_s2: the braking of a careful ego driver [m/s^2] (the car brakes up to 8).
    ego_reaction_s: the ego driver's reaction time [s].
    margin_m: extra distance on top of the stopping distances [m].
    ego_near_m: the ego closer than this to the crossing (in any direction) also blocks it [m].
    """

    traffic_decel_m_s2: float = 3.0
    ego_decel_m_s2: float = 4.0
    ego_reaction_s: float = 0.5
    margin_m: float = 5.0
    ego_near_m: float = 6.0

    def ego_stopping_distance(self, speed_m_s: float) -> float:
        """How far ahead of its front the ego needs to be able to stop comfortably [m]."""
        v = max(speed_m_s, 0.0)
        return v * self.ego_reaction_s + v * v / (2.0 * self.ego_decel_m_s2) + self.margin_m


@dataclass(frozen=True)
class SpawnRules:
    """Where agents may be placed at ``reset``.

    ego_clearance_m: nothing within this distance of the ego's origin [m].
    path_clearance_m: no vehicle body within this distance of the ego's first 2 s of path [m].
    vehicle_gap_m: minimum bumper-to-bumper gap between vehicles placed on one lane [m].
    lane_end_clearance_m: vehicles are placed at least this far before the end of their lane [m].
    out_of_view: place agents only outside the ego camera's view wedge (``DynamicTrafficConfig``'s
        view settings, from the start pose), so the first frame shows no traffic and it flows into
        view. Off by default: the episode then starts with traffic in view; either way nobody
        appears, vanishes or jumps during an episode.
    """

    ego_clearance_m: float = 12.0
    path_clearance_m: float = 1.5
    vehicle_gap_m: float = 8.0
    lane_end_clearance_m: float = 30.0
    out_of_view: bool = False


@dataclass(frozen=True)
class DynamicTrafficConfig:
    """Everything about the dynamic traffic; ``density`` comes from the env option ``traffic_density``.

    vehicles_per_km, pedestrians_per_km: agents per km of road at density 1 [1/km].
    ego_length_m, ego_width_m: the footprint that traffic keeps its gap to, centred on the ego's
        origin, while the ego's vehicle is unknown; covers the car (4.5 x 1.8 m) and the motorcycle.
        The env tells the traffic its vehicle (``DynamicTraffic.set_ego_vehicle``), and then the
        vehicle's own body-and-wheels rectangle is used: 4.5 x 1.8 m for the car, 2.2 x 1.04 m for
        the motorcycle (a generous box round a small ego makes a vehicle turning past it wait for
        it while it waits for the vehicle) [m].
    view_half_angle_rad, view_far_m, view_back_m: agents outside this wedge are hidden from the
        renderer (alpha 0): its apex is ``view_back_m`` behind the ego, which contains the front
        camera's wedge (and the chase camera's), its reach the far plane (from the apex). Its half
        angle is the front camera's horizontal half field of view plus ``view_margin_rad`` (the ego's
        turning within a step), and never less than ``view_half_angle_rad``: the default 90-degree
        camera's 45 degrees plus the margin [rad, m, m].
    view_margin_rad: see above [rad].
    sync_radius_m: hidden agents are moved in PyBullet only within this distance of the ego (contacts
        need them there); the rest are moved when they come into view or near [m].
    """

    vehicles_per_km: float = 25.0
    pedestrians_per_km: float = 40.0
    ego_length_m: float = 5.0
    ego_width_m: float = 2.0
    view_half_angle_rad: float = 0.785 + 0.1
    view_margin_rad: float = 0.1
    view_far_m: float = 160.0
    view_back_m: float = 10.0
    sync_radius_m: float = 25.0
    vehicle: VehicleBehaviour = field(default_factory=VehicleBehaviour)
    pedestrian: PedestrianBehaviour = field(default_factory=PedestrianBehaviour)
    safety: CrossingSafety = field(default_factory=CrossingSafety)
    spawn: SpawnRules = field(default_factory=SpawnRules)

    def counts(self, density: float, road_km: float) -> tuple[int, int]:
        """(vehicles, pedestrians) for a density (0..1) and a town's road length [km]."""
        if not 0.0 <= density <= 1.0:
            raise ValueError(f"traffic density must be within 0..1, got {density}")
        return (int(round(density * self.vehicles_per_km * road_km)),
                int(round(density * self.pedestrians_per_km * road_km)))
