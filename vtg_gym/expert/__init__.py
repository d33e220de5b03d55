"""The privileged expert autopilot: the data collector's driver and the benchmark's upper bound.

It reads ``env.unwrapped.privileged()`` (route, ego state, vehicle spec, other road users) and the town's
road graph, follows the route's lane centre with pure pursuit (plus yaw-rate damping, which keeps the
short motorcycle from fishtailing after a perturbation), tracks a target speed (40 km/h by default) with
a PI controller on acceleration, slows for curves, follows vehicles ahead at a time gap, stops for
pedestrians and vehicles in its path (earlier for vehicles turning across it; it creeps past a standing
vehicle that its swept footprint clears), brakes for anyone in the footprint it will sweep along the
path it actually drives (``vtg_gym.expert.paths``: after a perturbation, or half-way round a turn,
that is not straight ahead of its heading), yields to vehicles whose way ahead crosses its own by
stopping outside their swept path, or goes on when it can no longer stop there
(``vtg_gym.expert.conflicts``), and waits before a junction while a vehicle whose way meets its own is
inside it (``vtg_gym.expert.junctions``). Should it still stand a while for standing vehicles only,
each waiting for the other, it creeps on where its own swept path is clear (the deadlock breaker).
It drives any vehicle: every gain is scaled by the vehicle's spec.
``vtg_gym.expert.sb3.ExpertPolicy`` wraps it as a Stable-Baselines3 policy for imitation's DAgger.
"""

from vtg_gym.expert.agent import ExpertAgent
from vtg_gym.expert.config import ExpertConfig

__all__ = ["ExpertAgent", "ExpertConfig"]
