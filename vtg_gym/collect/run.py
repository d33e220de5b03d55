"""``collect(out, config, workers)``: record the missing episodes of a run and summarise the dataset."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

from vtg_gym.collect.plan import CollectConfig
from vtg_gym.jobs.backend import LOCAL, Backend
from vtg_gym.jobs.pool import run_all
from vtg_gym.jobs.recording import RecordConfig
from vtg_gym.collect.summary import format_summary, summarize
from vtg_gym.dataset.store import create, episode_ids, read_attrs, read_meta, remove_stale_temporaries
from vtg_gym.progress import progress_bar

JOB = "vtg_gym.collect.episode:record_episode"


class CollectError(RuntimeError):
    """A run cannot start: e.g. the directory holds another run's data."""


@dataclass
class CollectResult:
    episodes_total: int
    episodes_run: int
    frames_run: int
    wall_s: float
    summary: dict

    @property
    def frames_per_s(self) -> float:
        return self.frames_run / self.wall_s if self.wall_s > 0 else 0.0


def _check_resume(out: Path, cfg: CollectConfig, resume: bool) -> None:
    meta = read_meta(out)
    done = episode_ids(out)
    if meta is None:
        if done:
            raise CollectError(f"{out} holds episodes but no dataset.json: not a collector's directory")
        return
    if done and not resume:
        raise CollectError(f"{out} already holds {len(done)} episodes; pass --resume to continue that run, "
                           "or choose another --out")
    old = meta.get("collect")
    if old is not None:  # options added since that run was written count at their defaults
        old = {**CollectConfig().to_json(), **old}
    if old is not None and old != cfg.to_json():
        diff = {k: (old.get(k), v) for k, v in cfg.to_json().items() if old.get(k) != v}
        raise CollectError(f"{out} was collected with other options; differences (old, new): {diff}. "
                           "Resume with the same options or choose another --out")


def _report_videos(out: Path, record: RecordConfig) -> None:
    """``--record-max``: keep the first ``max_videos`` videos by episode id; say how many there are."""
    from vtg_gym.collect.episode import video_path

    videos = [p for p in (video_path(out, i) for i in episode_ids(out)) if p.is_file()]
    if record.max_videos:
        for p in videos[record.max_videos:]:
            p.unlink()
        videos = videos[:record.max_videos]
    print(f"videos ({record.mode}): {len(videos)} in {out / 'episodes'}")


def collect(out: str | Path, cfg: CollectConfig, workers: int = 1, resume: bool = False,
            progress: bool = True, backend: Backend = LOCAL, record: RecordConfig = RecordConfig()) -> CollectResult:
    """Record every episode of ``cfg`` that ``out`` lacks, with ``workers`` processes (on ``backend``;
    ``record``: which episodes keep an MP4 beside their ``.npz``; the data are the same either way).
    Ctrl-C (or SIGTERM after ``interrupt_on_signals``) keeps the finished episodes, says how to go on
    and re-raises."""
    out = Path(out)
    _check_resume(out, cfg, resume)
    create(out, {"collect": cfg.to_json(), "writer": "vtg_gym.collect"})
    remove_stale_temporaries(out)
    plan = cfg.episodes()
    done = set(episode_ids(out))
    unknown = sorted(done - {s.episode_id for s in plan})
    if unknown:
        raise CollectError(f"{out} holds episodes {unknown[:5]}... that this run's plan does not have")
    todo = [s for s in plan if s.episode_id not in done]
    bar = None
    if progress:
        bar = progress_bar(len(plan), initial=len(done), unit="ep", desc="collect")
    t0 = time.perf_counter()
    count = {"ran": 0, "frames": 0}

    def finished(spec, attrs) -> dict[str, str]:
        count["ran"] += 1
        count["frames"] += int(attrs["steps"])
        return {"frames_s": f"{count['frames'] / (time.perf_counter() - t0):.0f}", "last": attrs["outcome"]}

    interrupted = run_all(JOB, todo, (str(out), cfg, record), workers, finished, bar, backend)
    if record.enabled:
        _report_videos(out, record)
    ran, frames = count["ran"], count["frames"]
    wall = time.perf_counter() - t0
    total_ids = episode_ids(out)
    summary = summarize([read_attrs(out, i) for i in total_ids])
    print(format_summary(summary))
    print(f"this run: {ran} episodes, {frames} frames in {wall:.1f} s = {frames / wall if wall else 0:.1f} frames/s "
          f"with {workers} worker(s) ({backend.name}); dataset: {len(total_ids)}/{len(plan)} episodes in {out}")
    if interrupted:
        print(f"interrupted: finished episodes are kept; continue with --resume "
              f"({len(plan) - len(total_ids)} to go)", file=sys.stderr)
        raise KeyboardInterrupt
    return CollectResult(len(total_ids), ran, frames, wall, summary)
