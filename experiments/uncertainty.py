"""VTGNet's uncertainty as a failure warning (paper V-C), and what a safe-stop on it does.

    python -m experiments.uncertainty --checkpoint agents/checkpoints/vtgnet.pt --data DATA \\
        --run runs/table4/vtgnet [--safe-stop-run runs/uncertainty/safe_stop] --out experiments/results/uncertainty

1. **Threshold**: VTGNet's predicted sigma (the mean standard deviation of its plan's positions, m) on
   every trajectory sample of the validation split of DATA (``--split all``: every episode of a held-out
   dataset); the threshold is its ``--quantile`` (0.99: one sample in a hundred of normal driving is above it).
2. **Failure capture** on a benchmark run of VTGNet (``--run``, whose episode files trace sigma per
   step): the share of failed episodes (collision or off route) whose sigma exceeded the threshold
   within ``--window-s`` (2 s) before the failure; the paper reports 80%. Timeouts are counted apart.
3. **False alarms**: on successful episodes, how often sigma rises above the threshold (a rise within
   1 s of the previous one is the same alarm), per km driven; and the share of all 2 s windows of
   successful driving in which sigma is above the threshold: what a signal that knows nothing would flag.
   With DATA, the same at several quantiles (``SWEEP_QUANTILES``): the warning's trade-off; and sigma by
   speed, against where the failures' last 2 s fall. ``--signals``: the same trade-off for other traced
   signals (``SIGNALS``: the near-term lateral sigma, the speed's sigma, the plan's jump between steps,
   the spread of Monte Carlo dropout or of an ensemble), at quantiles of each over the run's own
   successful driving; with ``--signal-threshold-run`` (a validation run of another benchmark seed)
   also at a held-out threshold, each signal's ``--quantile`` over that run's successful driving.
4. **Safe-stop** (``--safe-stop-run``: the same episodes with ``--agent-kwargs '{"safe_stop_sigma_m": T}'``
   or ``safe_stop_spread_m``, named in the report from the run's ``benchmark.json``; the same
   benchmark seed and ``--episodes-per-task``, since a run of other weathers is refused):
   failures prevented (failed without, succeeded with) and the episodes it turned into timeouts.

Writes ``OUT/uncertainty.md`` and ``OUT/uncertainty.json``; ``--threshold`` skips step 1.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from agents.data.splits import EVAL_SPLITS
from experiments.compare_runs import check_same_episode
from experiments.paths import portable
from vtg_gym.benchmark.runner import read_episodes
from vtg_gym.outcome import CRASHES, Outcome

FAILURES = CRASHES  # the failures the safe-stop can prevent (not timeouts)


def validation_sigma(checkpoint: str, data: list[str], split: str = "val") -> np.ndarray:
    """Predicted sigma [m] of every trajectory sample of ``split`` of ``data`` (the model's own split; "all"
    for a held-out dataset the model never trained on)."""
    import torch

    from agents.data.offline import OfflineData
    from agents.evaluate import predict
    from agents.train.checkpoint import load_model

    torch.set_num_threads(1)
    model, doc = load_model(checkpoint)
    tc = doc.get("train", {}).get("config", {})
    mc = doc["model"]["config"]
    d = OfflineData(data, (mc["input_height"], mc["input_width"]), tc.get("split", (0.7, 0.1, 0.2)),
                    tc.get("seed", 0), frame_splits=())
    pred = predict(model, d, split, doc["model"]["name"])
    if pred.log_var is None:
        raise ValueError(f"{checkpoint} has no uncertainty head")
    return np.exp(0.5 * pred.log_var[:, :, :2]).mean(axis=(1, 2))


def load_episodes(run: str) -> dict[str, dict]:
    """Episode documents (with traces) of a benchmark run, by task/index key."""
    eps = {}
    for doc in read_episodes(run):
        if "trace" not in doc or "sigma_m" not in doc["trace"]:
            raise ValueError(f"{run}: episode {doc['task']}/{doc['index']} has no sigma trace: rerun the benchmark "
                             f"with this version of vtg_gym")
        eps[f"{doc['task']}/{doc['index']:04d}"] = doc
    if not eps:
        raise ValueError(f"{run} holds no benchmark episodes")
    return eps


def alarm_times(t: np.ndarray, sigma: np.ndarray, threshold: float, merge_s: float = 1.0) -> list[float]:
    """Times at which sigma rises above ``threshold`` (rises within ``merge_s`` of the last merge)."""
    above = np.nan_to_num(sigma, nan=0.0) > threshold
    rises = np.flatnonzero(above & ~np.concatenate([[False], above[:-1]]))
    out: list[float] = []
    for i in rises:
        if not out or t[i] - out[-1] > merge_s:
            out.append(float(t[i]))
    return out


def sigma_trace(episode: dict, signal: str = "sigma_m") -> np.ndarray:
    """An episode's ``signal`` per step (sigma [m] by default), NaN where the agent had none yet
    (``None`` in the JSON)."""
    if signal not in episode["trace"]:
        raise ValueError(f"episode {episode['task']}/{episode['index']} has no {signal!r} trace (it has "
                         f"{sorted(episode['trace'])}): rerun the benchmark with this version of the agent")
    return np.asarray([np.nan if v is None else v for v in episode["trace"][signal]], float)


def capture(eps: dict[str, dict], threshold: float, window_s: float, signal: str = "sigma_m") -> dict:
    failed = [e for e in eps.values() if e["outcome"] in FAILURES]
    flagged = []
    for e in failed:
        t = np.asarray(e["trace"]["time_s"], float)
        s = sigma_trace(e, signal)
        end = float(e["time_s"])
        recent = t >= end - window_s
        flagged.append(bool(np.any(np.nan_to_num(s[recent]) > threshold)))
    ok = [e for e in eps.values() if e["outcome"] == Outcome.SUCCESS]
    alarms, km = 0, 0.0
    for e in ok:
        t = np.asarray(e["trace"]["time_s"], float)
        s = sigma_trace(e, signal)
        alarms += len(alarm_times(t, s, threshold))
        km += float(e["trace"]["route_progress_m"][-1]) / 1000.0
    by_kind: dict[str, list[int]] = {}
    for e, f in zip(failed, flagged):
        kind = e["collision"] if e["outcome"] == Outcome.COLLISION else e["outcome"]
        by_kind.setdefault(kind, [0, 0])
        by_kind[kind][0] += int(f)
        by_kind[kind][1] += 1
    return {"episodes": len(eps), "failures": len(failed), "flagged": int(sum(flagged)),
            "flagged_share": float(np.mean(flagged)) if failed else float("nan"),
            "by_kind": {k: {"flagged": a, "failures": b} for k, (a, b) in sorted(by_kind.items())},
            "timeouts": sum(1 for e in eps.values() if e["outcome"] == Outcome.TIMEOUT),
            "successes": len(ok), "success_km": km, "false_alarms": alarms,
            "false_alarms_per_km": alarms / km if km > 0 else float("nan")}


#: Quantiles of the threshold's sigma samples at which the trade-off table is drawn.
SWEEP_QUANTILES = (0.5, 0.75, 0.9, 0.95, 0.99)


def normal_window_rate(eps: dict[str, dict], threshold: float, window_s: float, stride_s: float = 1.0,
                       signal: str = "sigma_m") -> float:
    """Share of the ``window_s`` windows (one every ``stride_s``) of successful episodes in which sigma exceeds
    ``threshold``: the flag rate of a signal that knows nothing, to set the failure capture beside."""
    hits, n = 0, 0
    for e in eps.values():
        if e["outcome"] != Outcome.SUCCESS:
            continue
        t = np.asarray(e["trace"]["time_s"], float)
        above = np.nan_to_num(sigma_trace(e, signal)) > threshold
        for start in np.arange(t[0], t[-1] - window_s, stride_s):
            hits += bool(np.any(above[(t >= start) & (t < start + window_s)]))
            n += 1
    return hits / n if n else float("nan")


def sweep(eps: dict[str, dict], sigma: np.ndarray, window_s: float) -> list[dict]:
    """Failure capture, false alarms and the normal-driving window rate at several quantiles of ``sigma``."""
    rows = []
    for q in SWEEP_QUANTILES:
        thr = float(np.quantile(sigma, q))
        c = capture(eps, thr, window_s)
        rows.append({"quantile": q, "threshold_m": thr, "flagged_share": c["flagged_share"],
                     "false_alarms_per_km": c["false_alarms_per_km"],
                     "normal_window_rate": normal_window_rate(eps, thr, window_s)})
    return rows


#: The per-step signals of ``agents.closed_loop.TrajectoryAgent.signals`` that can warn of a failure.
SIGNALS = {"sigma_m": "sigma, x and y, all 22 points (m)", "sigma_lat_m": "sigma, x, first 1.5 s (m)",
           "sigma_v_m_s": "sigma of the speed, all 22 points (m/s)",
           "plan_jump_m": "plan jump since the last step, first 1.5 s (m)",
           "mc_spread_m": "spread of the plans with dropout on, x and y, all 22 points (m)",
           "ensemble_spread_m": "spread of the ensemble's plans, x and y, all 22 points (m)"}


def successful_values(eps: dict[str, dict], signal: str) -> np.ndarray:
    """``signal`` at every step of the run's successful episodes (steps without a value left out)."""
    ok = [sigma_trace(e, signal) for e in eps.values() if e["outcome"] == Outcome.SUCCESS]
    values = np.concatenate(ok) if ok else np.zeros(0)
    values = values[~np.isnan(values)]
    if values.size == 0:
        raise ValueError(f"no successful episode of the run traces {signal!r}")
    return values


def signal_sweep(eps: dict[str, dict], signal: str, window_s: float) -> list[dict]:
    """``signal``'s trade-off on the run itself: thresholds at ``SWEEP_QUANTILES`` of its values over
    every step of the successful episodes; at each, the failures flagged within ``window_s`` and the
    share of ``window_s`` windows of successful driving flagged. No threshold is chosen here: a signal
    that warns flags failures far more often than normal windows at some quantile."""
    values = successful_values(eps, signal)
    rows = []
    for q in SWEEP_QUANTILES:
        thr = float(np.quantile(values, q))
        c = capture(eps, thr, window_s, signal)
        rows.append({"signal": signal, "quantile": q, "threshold": thr, "flagged_share": c["flagged_share"],
                     "normal_window_rate": normal_window_rate(eps, thr, window_s, signal=signal)})
    return rows


def held_out_capture(eps: dict[str, dict], threshold_eps: dict[str, dict], signal: str, quantile: float,
                     window_s: float) -> dict:
    """``capture`` of ``signal`` on ``eps`` at a threshold chosen elsewhere: its ``quantile`` over the
    successful driving of ``threshold_eps`` (a validation run: another benchmark seed), with the share
    of ``window_s`` windows of successful driving it flags."""
    threshold = float(np.quantile(successful_values(threshold_eps, signal), quantile))
    c = capture(eps, threshold, window_s, signal)
    c["normal_window_rate"] = normal_window_rate(eps, threshold, window_s, signal=signal)
    return {"signal": signal, "quantile": quantile, "threshold": threshold, **c}


#: Speed bins [m/s] of the sigma-by-speed table (the benchmark's target speed is 40 km/h, 11.1 m/s).
SPEED_EDGES = (0.0, 0.5, 3.0, 7.0, 9.0, float("inf"))


def sigma_by_speed(eps: dict[str, dict], threshold: float, window_s: float = 2.0) -> list[dict]:
    """Every step of every episode by the vehicle's speed: share of steps, median sigma, share above
    ``threshold``, and the share of the failures' last ``window_s`` that fall in the bin (where a warning
    is needed)."""
    sig, speed, last = [], [], []
    for e in eps.values():
        t = np.asarray(e["trace"]["time_s"], float)
        sig.append(sigma_trace(e))
        speed.append(np.asarray(e["trace"]["speed"], float))
        last.append((t >= float(e["time_s"]) - window_s) & (e["outcome"] in FAILURES))
    s, v, f = np.concatenate(sig), np.concatenate(speed), np.concatenate(last)
    ok = ~np.isnan(s)
    rows = []
    for lo, hi in zip(SPEED_EDGES[:-1], SPEED_EDGES[1:]):
        m = ok & (v >= lo) & (v < hi)
        rows.append({"speed_lo": lo, "speed_hi": hi, "step_share": float(m.sum() / max(ok.sum(), 1)),
                     "median_sigma_m": float(np.median(s[m])) if m.any() else float("nan"),
                     "above_share": float(np.mean(s[m] > threshold)) if m.any() else float("nan"),
                     "failure_window_share": float((m & f).sum() / max((ok & f).sum(), 1))})
    return rows


def safe_stop_effect(base: dict[str, dict], stop: dict[str, dict]) -> dict:
    """The safe-stop run against the run without it, on the episodes both drove (which must be the same
    episodes: the same seed and weather, i.e. the same benchmark seed and --episodes-per-task)."""
    common = sorted(set(base) & set(stop))
    if not common:
        raise ValueError("the safe-stop run shares no episode (task, index) with --run")
    for k in common:
        check_same_episode(base[k], stop[k], "the safe-stop run", k)
    prevented = [k for k in common if base[k]["outcome"] in FAILURES and stop[k]["outcome"] == Outcome.SUCCESS]
    new_timeouts = [k for k in common if base[k]["outcome"] != Outcome.TIMEOUT and stop[k]["outcome"] == Outcome.TIMEOUT]
    lost = [k for k in common if base[k]["outcome"] == Outcome.SUCCESS and stop[k]["outcome"] != Outcome.SUCCESS]
    return {"episodes": len(common),
            "success_without": sum(base[k]["outcome"] == Outcome.SUCCESS for k in common),
            "success_with": sum(stop[k]["outcome"] == Outcome.SUCCESS for k in common),
            "failures_without": sum(base[k]["outcome"] in FAILURES for k in common),
            "failures_with": sum(stop[k]["outcome"] in FAILURES for k in common),
            "failures_prevented": len(prevented), "new_timeouts": len(new_timeouts),
            "successes_lost": len(lost)}


#: The agent's safe-stop thresholds (``--agent-kwargs``) and the reading each one compares.
SAFE_STOP_READS = {"safe_stop_sigma_m": "sigma", "safe_stop_spread_m": "the plans' spread"}


def safe_stop_setting(run: str) -> dict[str, float]:
    """The safe-stop thresholds the run was driven with, from its ``benchmark.json`` (those of
    ``SAFE_STOP_READS`` that are on); {} where the file is missing."""
    path = Path(run) / "benchmark.json"
    if not path.exists():
        return {}
    kwargs = json.loads(path.read_text()).get("agent_kwargs") or {}
    return {k: float(kwargs[k]) for k in SAFE_STOP_READS if kwargs.get(k)}


#: How the threshold's samples are named in the report, by the split they came from.
SAMPLE_KIND = {"val": "validation", "test": "test", "train": "training", "all": "held-out"}


def render(doc: dict) -> str:
    c = doc["capture"]
    lines = ["# VTGNet's uncertainty as a failure warning", "",
             f"Threshold: sigma > {doc['threshold_m']:.3f} m "
             + (f"(the {doc['quantile']:.2f} quantile of {doc['validation_samples']} "
                f"{SAMPLE_KIND.get(doc.get('validation_split', 'val'), 'validation')} samples)"
                if doc.get("validation_samples") else "(given)"), "",
             f"Benchmark run: `{doc['run']}`, {c['episodes']} episodes.", "",
             "| | value |", "|---|---|",
             f"| failures (collision, off route) | {c['failures']} |",
             f"| flagged within {doc['window_s']:.0f} s before the failure | {c['flagged']} "
             f"({100 * c['flagged_share']:.1f}%; the paper: 80%) |"]
    for kind, v in c["by_kind"].items():
        lines.append(f"| flagged, {kind} | {v['flagged']} / {v['failures']} |")
    lines += [f"| timeouts (not counted as failures here) | {c['timeouts']} |",
              f"| successful episodes | {c['successes']} ({c['success_km']:.1f} km) |",
              f"| false alarms on them | {c['false_alarms']} ({c['false_alarms_per_km']:.2f} per km) |",
              f"| {doc['window_s']:.0f} s windows of successful driving above the threshold | "
              f"{100 * c['normal_window_rate']:.1f}% |", ""]
    if doc.get("sweep"):
        lines += ["## The trade-off: other thresholds", "",
                  f"A failure counts as flagged when sigma exceeds the threshold within {doc['window_s']:.0f} s before it; "
                  "a signal that warns must flag failures more often than it flags any such window of successful driving.",
                  "", "| quantile | threshold (m) | failures flagged | windows of normal driving flagged | false alarms per km |",
                  "|---|---|---|---|---|"]
        lines += [f"| {r['quantile']:.2f} | {r['threshold_m']:.3f} | {100 * r['flagged_share']:.1f}% | "
                  f"{100 * r['normal_window_rate']:.1f}% | {r['false_alarms_per_km']:.2f} |" for r in doc["sweep"]]
        lines.append("")
    if doc.get("signals"):
        lines += ["## Other signals, on the run itself", "",
                  "Thresholds at quantiles of each signal over every step of the run's successful episodes "
                  "(no held-out choice: the trade-off only). A signal that warns flags failures (within "
                  f"{doc['window_s']:.0f} s before) far more often than {doc['window_s']:.0f} s windows of successful driving.", "",
                  "| signal | quantile | threshold | failures flagged | windows of normal driving flagged |",
                  "|---|---|---|---|---|"]
        lines += [f"| {SIGNALS.get(r['signal'], r['signal'])} | {r['quantile']:.2f} | {r['threshold']:.3f} | "
                  f"{100 * r['flagged_share']:.1f}% | {100 * r['normal_window_rate']:.1f}% |"
                  for rows in doc["signals"].values() for r in rows]
        lines.append("")
    if doc.get("signal_capture"):
        lines += [f"## Other signals at a held-out threshold (the {doc['quantile']:.2f} quantile of each over "
                  f"the successful driving of `{doc['signal_threshold_run']}`)", "",
                  "| signal | threshold | failures flagged | by class | false alarms per km | "
                  f"{doc['window_s']:.0f} s windows of normal driving flagged |", "|---|---|---|---|---|---|"]
        for r in doc["signal_capture"].values():
            kinds = ", ".join(f"{k} {v['flagged']} / {v['failures']}" for k, v in r["by_kind"].items())
            lines.append(f"| {SIGNALS.get(r['signal'], r['signal'])} | {r['threshold']:.3f} | {r['flagged']} / "
                         f"{r['failures']} ({100 * r['flagged_share']:.1f}%) | {kinds} | {r['false_alarms_per_km']:.2f} | "
                         f"{100 * r['normal_window_rate']:.1f}% |")
        lines.append("")
    if doc.get("by_speed"):
        lines += ["## Sigma by speed (every step of the run)", "",
                  "| speed (m/s) | steps | median sigma (m) | steps above the threshold | "
                  f"failures' last {doc['window_s']:.0f} s |",
                  "|---|---|---|---|---|"]
        lines += [f"| {r['speed_lo']:g}-{r['speed_hi']:g} | {100 * r['step_share']:.1f}% | {r['median_sigma_m']:.3f} | "
                  f"{100 * r['above_share']:.2f}% | {100 * r['failure_window_share']:.1f}% |" for r in doc["by_speed"]]
        lines.append("")
    if "safe_stop" in doc:
        s = doc["safe_stop"]
        setting = doc.get("safe_stop_setting") or {}
        rule = " or ".join(f"{SAFE_STOP_READS.get(k, k)} > {v:.3f} m" for k, v in setting.items()) or "an unknown setting"
        lines += [f"## Safe-stop at {rule} (`{doc['safe_stop_run']}`)", "",
                  f"Against `{doc.get('safe_stop_base', doc['run'])}` without it, on the {s['episodes']} episodes "
                  "both runs hold (the same seeds, weathers and routes).", "",
                  "| | without | with |", "|---|---|---|",
                  f"| successes | {s['success_without']} | {s['success_with']} |",
                  f"| failures (collision, off route) | {s['failures_without']} | {s['failures_with']} |", "",
                  f"Failures prevented: {s['failures_prevented']}; episodes turned into timeouts: "
                  f"{s['new_timeouts']}; successes lost: {s['successes_lost']} (of {s['episodes']}).", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m experiments.uncertainty", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", default="", help="the VTGNet checkpoint ('' = the released one)")
    p.add_argument("--data", nargs="*", default=[], help="dataset directories (the model's), for the threshold")
    p.add_argument("--threshold", type=float, default=0.0, help="use this sigma threshold [m] instead")
    p.add_argument("--split", default="val", choices=EVAL_SPLITS,
                   help="which episodes of DATA set the threshold ('all': a held-out dataset)")
    p.add_argument("--quantile", type=float, default=0.99, help="validation quantile of sigma for the threshold")
    p.add_argument("--run", required=True, help="benchmark run directory of VTGNet")
    p.add_argument("--safe-stop-run", default="", help="benchmark run of the same episodes with the safe-stop")
    p.add_argument("--safe-stop-base", default="",
                   help="the run without the safe-stop to set it against ('' = --run); it must drive the same "
                        "episodes, i.e. the same --seed and --episodes-per-task (e.g. a 20-episode run beside a "
                        "60-episode --run)")
    p.add_argument("--window-s", type=float, default=2.0, help="how long before a failure a flag counts [s]")
    p.add_argument("--signals", nargs="*", default=[], choices=sorted(SIGNALS),
                   help="traced signals whose trade-off on the run to add (e.g. sigma_lat_m plan_jump_m)")
    p.add_argument("--signal-threshold-run", default="",
                   help="a validation benchmark run (another --seed) whose successful driving sets each --signals "
                        "signal's threshold at --quantile; the failure capture and false alarms at it are added")
    p.add_argument("--out", default="experiments/results/uncertainty", help="output directory")
    args = p.parse_args(argv)
    try:
        doc: dict = {"run": portable(args.run), "window_s": args.window_s, "quantile": args.quantile}
        sigma = None
        if args.threshold > 0:
            doc["threshold_m"] = args.threshold
        else:
            if not args.data:
                raise ValueError("pass --data (to choose the threshold on validation episodes) or --threshold")
            from agents.release import released

            sigma = validation_sigma(args.checkpoint or str(released("vtgnet")), args.data, args.split)
            doc["threshold_m"] = float(np.quantile(sigma, args.quantile))
            doc["validation_samples"] = int(len(sigma))
            doc["validation_split"] = args.split
            doc["validation_sigma_median_m"] = float(np.median(sigma))
        base = load_episodes(args.run)
        doc["capture"] = capture(base, doc["threshold_m"], args.window_s)
        doc["capture"]["normal_window_rate"] = normal_window_rate(base, doc["threshold_m"], args.window_s)
        if sigma is not None:
            doc["sweep"] = sweep(base, sigma, args.window_s)
        if args.signals:
            doc["signals"] = {name: signal_sweep(base, name, args.window_s) for name in args.signals}
        if args.signal_threshold_run:
            if not args.signals:
                raise ValueError("--signal-threshold-run sets the thresholds of --signals: name them")
            held = load_episodes(args.signal_threshold_run)
            if set(held) & set(base) and any(held[k]["seed"] == base[k]["seed"] for k in set(held) & set(base)):
                raise ValueError(f"{args.signal_threshold_run} drives episodes of --run (the same seeds): a held-out "
                                 "threshold comes from another benchmark --seed")
            doc["signal_threshold_run"] = portable(args.signal_threshold_run)
            doc["signal_capture"] = {name: held_out_capture(base, held, name, args.quantile, args.window_s)
                                     for name in args.signals}
        doc["by_speed"] = sigma_by_speed(base, doc["threshold_m"], args.window_s)
        if args.safe_stop_run:
            doc["safe_stop_run"] = portable(args.safe_stop_run)
            without = load_episodes(args.safe_stop_base) if args.safe_stop_base else base
            doc["safe_stop_base"] = portable(args.safe_stop_base or args.run)
            doc["safe_stop"] = safe_stop_effect(without, load_episodes(args.safe_stop_run))
            doc["safe_stop_setting"] = safe_stop_setting(args.safe_stop_run)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "uncertainty.json").write_text(json.dumps(doc, indent=2))
    text = render(doc)
    (out / "uncertainty.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
