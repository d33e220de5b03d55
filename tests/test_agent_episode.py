"""Agents are told about an episode with an ``EpisodeDescription``, never handed the env: the benchmark
and the collector reset them with one, a privileged agent gets its inputs through ``info``, and the
expert driven so acts exactly as the expert that reads the env itself."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import vtg_gym  # noqa: F401
from vtg_gym.agent import EpisodeDescription, describe
from vtg_gym.benchmark.runner import BenchmarkConfig, run_benchmark
from vtg_gym.envs.privileged_info import PRIVILEGED_KEY
from vtg_gym.expert import ExpertAgent
from vtg_gym.vehicles.spec import get_vehicle_spec

SHORT = (60.0, 90.0)


class Recorder:
    """Records what ``reset`` is given and whether ``info`` holds the privileged inputs; brakes."""

    needs_camera = False
    needs_privileged = False
    seen: list = []

    def reset(self, episode):
        type(self).seen.append(("reset", episode))

    def act(self, obs, info):
        type(self).seen.append(("info", PRIVILEGED_KEY in info))
        return np.array([0.0, 0.0, 1.0], np.float32)


class PrivilegedRecorder(Recorder):
    needs_privileged = True
    seen: list = []


def test_the_description_holds_the_vehicle_the_control_period_the_camera_and_the_spaces():
    env = gym.make("vtg_gym/Drive-v0", vehicle="motorcycle", camera={"height": 44, "width": 100},
                   control_hz=10.0, route_length_m=SHORT)
    env.reset(seed=0)
    d = EpisodeDescription.of(env)
    assert d.vehicle == get_vehicle_spec("motorcycle") and d.dt_s == pytest.approx(0.1)
    assert (d.camera.height, d.camera.width) == (44, 100) and d.camera_enabled and not d.privileged_info
    assert d.observation_space == env.observation_space and d.action_space == env.action_space
    assert describe(d) is d and describe(env) == d
    with pytest.raises(TypeError, match="vtg_gym driving env"):
        EpisodeDescription.of(gym.make("CartPole-v1"))
    env.close()


@pytest.mark.parametrize("agent_class", [Recorder, PrivilegedRecorder])
def test_the_benchmark_resets_agents_with_a_description_and_privileged_inputs_only_when_asked(tmp_path, agent_class):
    agent_class.seen = []
    cfg = BenchmarkConfig(agent=f"{__name__}:{agent_class.__name__}", tasks=("NewVehicle-Empty",),
                          episodes_per_task=1, route_length_m=SHORT)
    run_benchmark(tmp_path / "bench", cfg, workers=1, progress=False)
    resets = [x for kind, x in agent_class.seen if kind == "reset"]
    infos = {x for kind, x in agent_class.seen if kind == "info"}
    assert len(resets) == 1 and isinstance(resets[0], EpisodeDescription), resets
    assert resets[0].vehicle.name == "motorcycle" and resets[0].privileged_info == agent_class.needs_privileged
    assert infos == {agent_class.needs_privileged}


def test_the_expert_reset_with_a_description_drives_as_the_expert_reset_with_the_env():
    def actions(privileged: bool) -> list[np.ndarray]:
        env = gym.make("vtg_gym/Drive-v0", traffic="dynamic", observation="state", route_length_m=SHORT,
                       privileged_info=privileged)
        expert = ExpertAgent()
        obs, info = env.reset(seed=3)
        expert.reset(EpisodeDescription.of(env) if privileged else env)
        out = []
        for _ in range(150):
            out.append(expert.act(obs, info))
            obs, _, term, trunc, info = env.step(out[-1])
            if term or trunc:
                break
        env.close()
        return out

    by_info, by_env = actions(True), actions(False)
    assert len(by_info) == len(by_env) > 50
    np.testing.assert_array_equal(np.stack(by_info), np.stack(by_env))


def test_the_expert_told_of_an_env_without_privileged_info_says_how_to_make_one():
    env = gym.make("vtg_gym/Drive-v0", observation="state", route_length_m=SHORT)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="privileged_info=True"):
        ExpertAgent().reset(EpisodeDescription.of(env))
    env.close()


def test_bench_privileged_info_prints_its_ratio():
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "experiments.bench_privileged_info", "--episodes", "1", "--rounds", "1",
                          "--route-length", "60", "90"], capture_output=True, text=True, check=True).stdout
    assert "actions identical" in out and "info / env steps/s:" in out, out
