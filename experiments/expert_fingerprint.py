"""A fingerprint of the expert on the benchmark: per episode its outcome, steps and the SHA-256 of its
whole trace and final position, on a fixed seed. A reshaping that must not change behaviour leaves
it bit-identical; compare with the committed one (recorded on the machine the notes name: another
CPU may round a last bit differently).

    python -m experiments.expert_fingerprint [--episodes-per-task 2] [--out FILE] [--check FILE]

``--check`` exits 1, naming the episodes that differ, when the run's fingerprint is not the file's.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path

import numpy as np

from vtg_gym.benchmark.runner import BenchmarkConfig

COMMITTED = Path(__file__).resolve().parent / "results" / "expert_fingerprint.json"
ROUTE_M = (120.0, 200.0)  #: route lengths of the fingerprint's episodes [m]


def fingerprint(episodes_per_task: int, seed: int = 0) -> dict[str, dict]:
    """``{task/index: {"outcome", "steps", "sha256"}}`` of the expert on every task; the hash covers the
    exact bytes of every step's action and the ego's position, yaw and speed (float64, unrounded)."""
    from vtg_gym.agent import make_agent
    from vtg_gym.benchmark.runner import start_episode
    from vtg_gym.benchmark.tasks import TASKS, task_episodes
    from vtg_gym.jobs.envs import EnvCache

    cfg = BenchmarkConfig(agent="expert", episodes_per_task=episodes_per_task, seed=seed, route_length_m=ROUTE_M)
    envs, agent, out = EnvCache(), make_agent("expert"), {}
    try:
        for task in TASKS:
            for ep in task_episodes(task, episodes_per_task, seed):
                env, obs, info = start_episode(envs, agent, cfg, ep)
                digest, steps = hashlib.sha256(), 0
                while True:
                    action = np.asarray(agent.act(obs, info), np.float32)
                    obs, _, terminated, truncated, info = env.step(action)
                    steps += 1
                    digest.update(action.tobytes())
                    digest.update(np.array([*info["position"], info["yaw"], info["speed"]], np.float64).tobytes())
                    if terminated or truncated:
                        break
                out[f"{task}/{ep.spec.index}"] = {"outcome": info["outcome"], "steps": steps,
                                                  "sha256": digest.hexdigest()}
    finally:
        envs.close()
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes-per-task", type=int, default=2, help="episodes per task (seed 0, 120-200 m routes)")
    p.add_argument("--out", default=None, help="write the fingerprint here")
    p.add_argument("--check", default=None, help=f"compare with this fingerprint (e.g. {COMMITTED.name})")
    args = p.parse_args(argv)
    fp = fingerprint(args.episodes_per_task)
    if args.out:
        Path(args.out).write_text(json.dumps(fp, indent=1, sort_keys=True) + "\n")
    if args.check:
        ref = json.loads(Path(args.check).read_text())
        differ = sorted(k for k in set(ref) | set(fp) if ref.get(k) != fp.get(k))
        print(f"{len(fp)} episodes; {len(differ)} differ from {args.check}" + (f": {differ}" if differ else ""))
        return 1 if differ else 0
    print(json.dumps(fp, indent=1, sort_keys=True))
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
