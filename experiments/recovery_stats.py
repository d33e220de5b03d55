"""Recovery in the data: applied steering differs from the expert's exactly in the noise periods, and
after each perturbation the lane offset returns within 0.5 m within 3 s.

    python experiments/recovery_stats.py DATA [--tolerance 0.5] [--window 3.0] [--json OUT]

DATA is a dataset written by ``python -m vtg_gym.collect`` (e.g. with the defaults).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from vtg_gym.collect.recovery import dataset_recovery
from vtg_gym.dataset import DatasetError, load


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("data", help="dataset directory")
    p.add_argument("--tolerance", type=float, default=0.5, help="lane-offset tolerance [m]")
    p.add_argument("--window", type=float, default=3.0, help="time allowed to recover after a perturbation [s]")
    p.add_argument("--json", default=None, help="also write the statistics to this JSON file")
    args = p.parse_args(argv)
    try:
        ds = load(args.data)
    except DatasetError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if len(ds) == 0:
        print(f"error: {args.data} holds no episodes", file=sys.stderr)
        return 2
    st = dataset_recovery(ds, args.tolerance, args.window)
    s = st["steering"]
    print(f"dataset {args.data}: {len(ds)} episodes")
    print(f"steering: {s['noise_steps']} noise steps, {s['noise_steps_differing']} differ from the expert "
          f"({s['clipped_in_noise']} equal because clipped at full lock); {s['clean_steps']} clean steps, "
          f"{s['clean_steps_differing']} differ; throttle/brake differ on {s['throttle_brake_differing']} steps")
    print(f"perturbations: {st['perturbations']} measured (+{st['censored_at_episode_end']} within {args.window} s "
          f"of an episode's end, not measured); {st['left_tolerance']} took the ego beyond {args.tolerance} m")
    print(f"recovered to |lane offset| <= {args.tolerance} m within {args.window} s: {st['recovered_within_window']}"
          f"/{st['perturbations']} = {100 * st['recovered_fraction']:.1f}%")
    rt, pk = st["recovery_time_s"], st["peak_offset_m"]
    print(f"recovery time after the perturbation ends [s]: median {rt['median']:.2f}, p95 {rt['p95']:.2f}, max {rt['max']:.2f}")
    print(f"peak |lane offset| per perturbation [m]: median {pk['median']:.2f}, p95 {pk['p95']:.2f}, max {pk['max']:.2f}")
    for q in st["not_recovered"][:10]:
        print(f"  not recovered: episode {q.episode_id}, steps {q.start}-{q.end}, peak {q.peak_offset_m:.2f} m")
    if args.json:
        doc = {k: v for k, v in st.items() if k != "not_recovered"}
        doc["not_recovered"] = [vars(q) for q in st["not_recovered"]]
        with open(args.json, "w") as f:
            json.dump(doc, f, indent=2, default=float)
    exact = s["clean_steps_differing"] == 0 and s["noise_steps_differing"] + s["clipped_in_noise"] == s["noise_steps"]
    return 0 if exact and np.isclose(st["recovered_fraction"], 1.0) else 1


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
