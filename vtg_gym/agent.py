"""The interface every driver implements, and the registry that names them.

An **agent** drives one episode at a time::

    agent = make_agent("expert")
    obs, info = env.reset(seed=s)
    agent.reset(env)                      # after env.reset: a privileged agent reads the new route
    while True:
        action = agent.act(obs, info)     # np.float32[3]: steer [-1, 1], throttle [0, 1], brake [0, 1]
        obs, reward, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break

The class attribute ``needs_camera`` says whether the agent looks at ``obs["image"]``. The benchmark
and the collector build the env with ``camera_enabled=needs_camera``, so a privileged agent (the
expert) does not pay for rendering. An agent may also declare ``env_options`` (a dict of
``DriveConfig`` keywords, e.g. ``{"camera": {"height": 88, "width": 200}}``) that it needs; the
benchmark merges them into the env's options, except the ones a task fixes (town, vehicle, traffic,
weather).

**Registry.** ``register_agent("name", factory)`` makes ``make_agent("name", **kwargs)`` (and
``python -m vtg_gym.benchmark --agent name``) call ``factory(**kwargs)``. A factory may be a callable
or a ``"module:attribute"`` string that is imported only when the agent is made. Without registering
anything, ``make_agent("package.module:factory")`` imports and calls that factory directly: this is
how ``agents/`` (VTGNet, CILRS, ...) plug in without editing vtg_gym. Worker processes (spawned, not
forked) re-create agents from ``agent_spec(name)``, a ``"module:attribute"`` string, so a factory
registered at run time must be a module-level callable.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any, Protocol, Union, runtime_checkable

import gymnasium as gym
import numpy as np


@runtime_checkable
class Agent(Protocol):
    """A driver: observation and info in, action out."""

    #: Whether ``act`` reads ``obs["image"]``; if False the env may skip rendering (zeros instead).
    needs_camera: bool

    def reset(self, env: gym.Env) -> None:
        """Start a new episode; called right after ``env.reset()``. A privileged agent may keep ``env``
        and call ``env.unwrapped.privileged()``; a learned agent ignores it and clears its history."""

    def act(self, obs: dict[str, Any], info: dict[str, Any]) -> np.ndarray:
        """The action for this step: ``np.float32[3]`` = steer (-1 right .. +1 left), throttle, brake."""


AgentFactory = Union[Callable[..., Agent], str]

#: name -> factory (a callable or a "module:attribute" string imported lazily).
_REGISTRY: dict[str, AgentFactory] = {
    "expert": "vtg_gym.expert:ExpertAgent",
    # Learned agents live in ``agents/`` (the ``agents`` extra); imported only when asked for.
    "vtgnet": "agents.closed_loop:TrajectoryAgent",  # any trajectory model checkpoint, tracked by a PID
    "cilrs": "agents.closed_loop:ControlAgent",  # CILRS / CILRS++ checkpoints: end-to-end control
    "cilrs_pp": "agents.closed_loop:cilrs_pp_agent",  # the same, defaulting to the released CILRS++
    "frame_planner": "agents.closed_loop:frame_planner_agent",  # trajectory agent, the released frame planner
    "expert_plan": "agents.closed_loop:ExpertPlanAgent",  # the expert's plan through the tracker (its check)
    "sb3": "vtg_gym.sb3_agent:SB3Agent",  # any saved Stable-Baselines3 model or SB3/imitation policy
}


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


def make_agent(name: str, **kwargs: Any) -> Agent:
    """Build an agent by registered name or ``"module:factory"`` spec, passing ``kwargs`` to its factory."""
    agent = resolve_factory(name)(**kwargs)
    check_agent(agent, name)
    return agent


def check_agent(agent: Any, name: str = "agent") -> None:
    """Raise TypeError if ``agent`` lacks ``needs_camera``, ``reset`` or ``act``."""
    missing = [a for a in ("reset", "act") if not callable(getattr(agent, a, None))]
    if not isinstance(getattr(agent, "needs_camera", None), bool):
        missing.append("needs_camera (bool)")
    if missing:
        raise TypeError(f"{name} ({type(agent).__name__}) does not implement the Agent protocol: missing {missing}")
