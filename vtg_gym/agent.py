"""The interface every driver implements, what it is told about an episode, and the table that names drivers.

An **agent** drives one episode at a time::

    agent = make_agent("expert")
    env = gym.make("vtg_gym/Drive-v0", privileged_info=agent.needs_privileged, camera_enabled=agent.needs_camera)
    obs, info = env.reset(seed=s)
    agent.reset(EpisodeDescription.of(env))   # after env.reset: what the agent may know of this episode
    while True:
        action = agent.act(obs, info)     # np.float32[3]: steer [-1, 1], throttle [0, 1], brake [0, 1]
        obs, reward, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break

**What an agent is told.** ``reset`` receives an :class:`EpisodeDescription` (the vehicle's public
spec, the control period, the camera, the spaces), never the env: an agent sees the world only through
``obs`` and ``info``. A privileged agent (the expert) reads the route, its own state and the other
road users from ``info["privileged"]``, which the env fills when it is made with
``privileged_info=True``: the agent says it needs that with ``needs_privileged = True``, and the
benchmark and the collector build its env so. For code written against the older call, the agents of
this suite still accept ``reset(env)``; :func:`describe` turns either into a description.

The class attribute ``needs_camera`` says whether the agent looks at ``obs["image"]``. The benchmark
and the collector build the env with ``camera_enabled=needs_camera``, so a privileged agent (the
expert) does not pay for rendering. An agent may also declare ``env_options`` (a dict of
``DriveConfig`` keywords, e.g. ``{"camera": {"height": 88, "width": 200}}``) that it needs; the
benchmark merges them into the env's options, except the ones a task fixes (town, vehicle, traffic,
weather).

**Names.** ``AGENTS`` (below) is the one table of the suite's drivers: name -> ``"module:attribute"``,
imported only when the agent is made. ``register_agent("name", factory)`` adds a user's own, so that
``make_agent("name", **kwargs)`` (and ``python -m vtg_gym.benchmark --agent name``) calls
``factory(**kwargs)``. Without registering anything, ``make_agent("package.module:factory")`` imports
and calls that factory directly. Worker processes (spawned, not forked) re-create agents from
``agent_spec(name)``, a ``"module:attribute"`` string, so a factory registered at run time must be a
module-level callable.
"""

from __future__ import annotations

import importlib
import json
import inspect
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, Union, runtime_checkable

import gymnasium as gym
import numpy as np

from vtg_gym.sensors.camera import CameraConfig
from vtg_gym.vehicles.spec import VehicleSpec


@dataclass(frozen=True)
class EpisodeDescription:
    """What an agent is told at the start of an episode (``Agent.reset``), instead of the env itself.

    vehicle: the ego vehicle's public spec (wheelbase, steering range, size, camera mount, limits).
    dt_s: the control period: seconds between two ``act`` calls [s].
    camera: the front camera's image size and optics.
    camera_enabled: whether ``obs["image"]`` is rendered (False: zeros).
    privileged_info: whether each ``info`` holds ``info["privileged"]``, the expert's inputs.
    observation_space, action_space: the spaces of the env as the agent meets it (after its wrappers).
    """

    vehicle: VehicleSpec
    dt_s: float
    camera: CameraConfig
    camera_enabled: bool
    privileged_info: bool
    observation_space: gym.Space
    action_space: gym.Space

    @classmethod
    def of(cls, env: gym.Env) -> "EpisodeDescription":
        """The description of the episode ``env`` (any wrapper stack over a vtg_gym driving env) is in."""
        base = env.unwrapped
        config = getattr(base, "config", None)
        if not hasattr(base, "vehicle_spec") or config is None:
            raise TypeError(f"an EpisodeDescription needs a vtg_gym driving env, got {type(base).__name__}")
        return cls(vehicle=base.vehicle_spec, dt_s=float(config.dt), camera=config.camera,
                   camera_enabled=bool(config.camera_enabled), privileged_info=bool(config.privileged_info),
                   observation_space=env.observation_space, action_space=env.action_space)


def describe(episode: "EpisodeDescription | gym.Env") -> EpisodeDescription:
    """``episode`` itself if it is a description, else the description of the env given (the older
    ``reset(env)`` call, still accepted by this suite's agents)."""
    return episode if isinstance(episode, EpisodeDescription) else EpisodeDescription.of(episode)


@runtime_checkable
class Agent(Protocol):
    """A driver: observation and info in, action out."""

    #: Whether ``act`` reads ``obs["image"]``; if False the env may skip rendering (zeros instead).
    needs_camera: bool
    #: (optional, default False) Whether ``act`` reads ``info["privileged"]``: the env is then made
    #: with ``privileged_info=True``.

    def reset(self, episode: EpisodeDescription) -> None:
        """Start a new episode; called right after ``env.reset()``. A learned agent clears its history
        and sets up what depends on the vehicle (e.g. a tracker's gains)."""

    def act(self, obs: dict[str, Any], info: dict[str, Any]) -> np.ndarray:
        """The action for this step: ``np.float32[3]`` = steer (-1 right .. +1 left), throttle, brake."""


AgentFactory = Union[Callable[..., Agent], str]

#: The suite's drivers: name -> "module:attribute", imported only when the agent is made.
#: Agents are named for how they drive; four are also named for the model they drive by default (its
#: released checkpoint in ``agents/checkpoints/``): ``vtgnet``, ``frame_planner`` and ``cilrs_pp`` are
#: ``trajectory`` / ``cilrs`` with that default, and take any other checkpoint of their kind too.
AGENTS: dict[str, str] = {
    "expert": "vtg_gym.expert:ExpertAgent",  # the privileged autopilot (reads info["privileged"])
    # Learned agents live in ``agents/`` (the ``agents`` extra); imported only when asked for.
    "trajectory": "agents.closed_loop:TrajectoryAgent",  # any trajectory-model checkpoint, tracked by a PID
    "vtgnet": "agents.closed_loop:TrajectoryAgent",  # the same agent; default: the released VTGNet
    "vtgnet_hazard": "agents.closed_loop:vtgnet_hazard_agent",  # the released VTGNet and hazard watch (AEB)
    "frame_planner": "agents.closed_loop:frame_planner_agent",  # the same; default: the released frame planner
    "cilrs": "agents.closed_loop:ControlAgent",  # any CILRS / CILRS++ checkpoint: end-to-end control
    "cilrs_pp": "agents.closed_loop:cilrs_pp_agent",  # the same; default: the released CILRS++
    "expert_plan": "agents.closed_loop:ExpertPlanAgent",  # the expert's plan through the tracker (its check)
    "sb3": "vtg_gym.sb3_agent:SB3Agent",  # any saved Stable-Baselines3 model or SB3/imitation policy
}

#: name -> factory: the table above plus what ``register_agent`` added in this process.
_REGISTRY: dict[str, AgentFactory] = dict(AGENTS)


def needs_privileged(agent: Any) -> bool:
    """Whether ``agent`` reads ``info["privileged"]`` (its optional ``needs_privileged``, default False)."""
    return bool(getattr(agent, "needs_privileged", False))


def register_agent(name: str, factory: AgentFactory, *, overwrite: bool = False) -> None:
    """Make ``make_agent(name, **kwargs)`` call ``factory(**kwargs)``.

    ``factory`` is a callable returning an :class:`Agent`, or a ``"module:attribute"`` string naming one.
    Registering a taken name raises ValueError unless ``overwrite=True``.
    """
    if not isinstance(name, str) or not name or ":" in name:
        raise ValueError(f"agent name must be a non-empty string without ':', got {name!r}")
    if not (callable(factory) or (isinstance(factory, str) and ":" in factory)):
        raise ValueError(f"agent factory for {name!r} must be a callable or a 'module:attribute' string, got {factory!r}")
    if name in _REGISTRY and not overwrite and _REGISTRY[name] != factory:
        raise ValueError(f"agent {name!r} is already registered (as {_REGISTRY[name]!r}); pass overwrite=True to replace it")
    _REGISTRY[name] = factory


def available_agents() -> list[str]:
    """The registered agent names."""
    return sorted(_REGISTRY)


def _import_attr(spec: str) -> Callable[..., Agent]:
    module_name, _, attr = spec.partition(":")
    if not module_name or not attr:
        raise ValueError(f"agent spec {spec!r} must look like 'package.module:factory'")
    try:
        module = importlib.import_module(module_name)
    except ImportError as e:
        raise ValueError(f"cannot import agent module {module_name!r} (from {spec!r}): {e}") from e
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"module {module_name!r} has no attribute {attr!r} (from agent spec {spec!r})")
        obj = getattr(obj, part)
    if not callable(obj):
        raise ValueError(f"{spec!r} is not callable")
    return obj


def resolve_factory(name: str) -> Callable[..., Agent]:
    """The factory behind a registered name or a ``"module:factory"`` spec."""
    if ":" in name:
        return _import_attr(name)
    if name not in _REGISTRY:
        raise ValueError(f"unknown agent {name!r}; registered agents are {available_agents()} "
                         "(or pass 'package.module:factory')")
    factory = _REGISTRY[name]
    return _import_attr(factory) if isinstance(factory, str) else factory


def agent_spec(name: str) -> str:
    """A ``"module:attribute"`` string that re-creates ``name``'s factory in another process."""
    if ":" in name:
        _import_attr(name)  # fail early with a clear message
        return name
    if name not in _REGISTRY:
        raise ValueError(f"unknown agent {name!r}; registered agents are {available_agents()} "
                         "(or pass 'package.module:factory')")
    factory = _REGISTRY[name]
    if isinstance(factory, str):
        return factory
    module, qualname = getattr(factory, "__module__", None), getattr(factory, "__qualname__", "")
    if not module or "<" in qualname or module == "__main__":
        raise ValueError(f"agent {name!r} is registered with {factory!r}, which worker processes cannot import; "
                         "register a module-level function or class, or a 'module:attribute' string")
    return f"{module}:{qualname}"


def agent_arguments(name: str, kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """The arguments ``make_agent(name, **kwargs)`` builds the agent with: ``kwargs`` over the factory's
    defaults, in its signature's order. A run's record names these rather than ``kwargs`` alone, since a
    default (say the trajectory agents' ``plan_fusion_s``) may change between versions of the suite.

    An argument the factory does not take is a TypeError naming the ones it does; a factory that takes
    ``**kwargs`` gets the extra names as they are.
    """
    kwargs = dict(kwargs or {})
    signature = inspect.signature(resolve_factory(name))
    try:
        bound = signature.bind_partial(**kwargs)
    except TypeError as e:
        accepted = [p for p in signature.parameters if signature.parameters[p].kind is not inspect.Parameter.VAR_KEYWORD]
        raise TypeError(f"agent {name!r} takes {accepted}; {e}") from e
    bound.apply_defaults()
    out: dict[str, Any] = {}
    for key, value in bound.arguments.items():
        if signature.parameters[key].kind is inspect.Parameter.VAR_KEYWORD:
            out.update(value)
        elif signature.parameters[key].kind is not inspect.Parameter.VAR_POSITIONAL:
            out[key] = value
    return out


def make_agent(name: str, **kwargs: Any) -> Agent:
    """Build an agent by registered name or ``"module:factory"`` spec, passing ``kwargs`` to its factory.
    An argument the factory does not take is a TypeError that names those it does."""
    agent_arguments(name, kwargs)
    agent = resolve_factory(name)(**kwargs)
    check_agent(agent, name)
    return agent


def check_buildable(name: str, kwargs: dict[str, Any] | None = None) -> None:
    """Build agent ``name`` once with ``kwargs`` and close it again: a ValueError saying why it cannot be
    built (an unknown option, a missing checkpoint), so that a run fails before it writes anything."""
    kwargs = dict(kwargs or {})
    try:
        agent = make_agent(name, **kwargs)
    except Exception as e:  # noqa: BLE001 - any failure to build the agent is the user's options
        raise ValueError(f"cannot make agent {name!r} with --agent-kwargs {json.dumps(kwargs)}: "
                         f"{type(e).__name__}: {e}") from e
    if hasattr(agent, "close"):
        agent.close()


def check_agent(agent: Any, name: str = "agent") -> None:
    """Raise TypeError if ``agent`` lacks ``needs_camera``, ``reset`` or ``act``."""
    missing = [a for a in ("reset", "act") if not callable(getattr(agent, a, None))]
    if not isinstance(getattr(agent, "needs_camera", None), bool):
        missing.append("needs_camera (bool)")
    if missing:
        raise TypeError(f"{name} ({type(agent).__name__}) does not implement the Agent protocol: missing {missing}")
