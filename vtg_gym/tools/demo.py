"""The Quickstart's main job on a small default: the whole chain of the suite in a few minutes.

1. collect a small expert dataset with AddNoise (one short episode per weather, Town01, car, dynamic traffic);
2. train VTGNet on it for a few steps (a small network: this shows the chain, not the paper's numbers);
3. evaluate it open loop on the test split (the paper's Table II metrics);
4. run the AddNoise benchmark for the expert (one episode per weather and task: the paper's Table IV layout);
5. write pictures of the world.

    python -m vtg_gym.tools.demo [--out demo_out] [--workers 2]

Each step is one of the suite's own commands (printed before it runs), so every step can be rerun,
resumed or scaled up on its own; rerunning the demo resumes what is already done.
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
import time
from pathlib import Path


def run(cmd: list[str]) -> None:
    print(f"\n$ {shlex.join(cmd)}", flush=True)
    subprocess.run([sys.executable, *cmd[1:]] if cmd[0] == "python" else cmd, check=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("demo_out"), help="output directory (default: demo_out)")
    ap.add_argument("--workers", type=int, default=2, help="worker processes for collection and benchmark (default: 2)")
    args = ap.parse_args(argv)
    out, workers = args.out, str(args.workers)
    t0 = time.perf_counter()
    data, model = out / "data", out / "vtgnet"
    run(["python", "-m", "vtg_gym.collect", "--out", str(data), "--episodes-per-weather", "1",
         "--route-length", "120", "200", "--workers", workers, "--seed", "0", "--resume"])
    run(["python", "-m", "agents.train", "--model", "vtgnet", "--data", str(data), "--out", str(model),
         "--input-height", "44", "--input-width", "100", "--width-mult", "0.35", "--epochs", "1",
         "--max-steps", "40", "--threads", "1", "--resume"])
    run(["python", "-m", "agents.evaluate", "--checkpoint", str(model / "best.pt"), "--data", str(data),
         "--out", str(model / "eval")])
    run(["python", "-m", "vtg_gym.benchmark", "--agent", "expert", "--episodes-per-task", "5",
         "--route-length", "120", "200", "--workers", workers, "--out", str(out / "benchmark")])
    run(["python", "-m", "vtg_gym.tools.pictures", "--out", str(out / "pictures")])
    print(f"\ndemo finished in {time.perf_counter() - t0:.0f} s; outputs in {out}/: data/ (dataset), vtgnet/ "
          "(checkpoints, eval/), benchmark/ (results.json, episodes.csv), pictures/")
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
