"""One HTML page from benchmark runs, with the same tables as markdown beside it.

    python -m vtg_gym.report runs/benchmark/expert runs/benchmark/vtgnet --out runs/report

``REPORT_DIR/index.html`` holds the Table IV grid of every run with 95% intervals and the paper's
rows, success by task and by weather, each town's map with every failure where it ended (coloured by
class), the uncertainty before each failure (agents that trace ``sigma_m``) and the per-episode table
with links to the recorded videos (``--record``). Pictures are PNG files next to it, links are
relative: the folder can be moved or served as it is. ``report.md`` has the tables.
"""

from __future__ import annotations

import argparse
import html
import os
import sys
from pathlib import Path

from vtg_gym.benchmark.paper import grid_markdown
from vtg_gym.report import figures
from vtg_gym.report.runs import Run, load_runs
from vtg_gym.outcome import Outcome, failure_class

STYLE = """body{font-family:sans-serif;margin:2em;max-width:1100px}table{border-collapse:collapse;font-size:13px}
td,th{border:1px solid #ccc;padding:3px 7px;text-align:right}th{background:#f3f3f3}td:first-child{text-align:left}
.fail{color:#b00}img{max-width:100%;border:1px solid #ddd;margin:4px 0}"""


def _md_table_html(lines: list[str]) -> str:
    """A markdown table (header, rule, rows) as an HTML table."""
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in lines if not line.startswith("|---")]
    out = ["<table>", "<tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in rows[0]) + "</tr>"]
    for r in rows[1:]:
        out.append("<tr>" + "".join(f"<td>{html.escape(c.strip('*'))}</td>" for c in r) + "</tr>")
    return "\n".join(out + ["</table>"])


def episode_rows(runs: list[Run], out: Path) -> list[list[str]]:
    """Per episode: run, task, index, weather, outcome, route %, time, video (relative link or '')."""
    rows = []
    for run in runs:
        for e in run.episodes:
            video = ""
            if e.get("video"):
                video = os.path.relpath(run.path / e["video"], out)
            rows.append([run.label, e["task"], str(e["index"]), e["weather"], failure_class(e)
                         if e["outcome"] != Outcome.SUCCESS else Outcome.SUCCESS.value, f"{100 * e['route_completion']:.1f}",
                         f"{e['time_s']:.1f}", video])
    return rows


def write_report(runs: list[Run], out: str | Path) -> Path:
    """Write ``index.html``, ``report.md`` and the pictures into ``out``; returns the page's path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    grid = grid_markdown({r.label: r.results for r in runs})
    pictures = [("Success by task", figures.success_bars(runs, "task", out / "success_by_task.png")),
                ("Success by weather", figures.success_bars(runs, "weather", out / "success_by_weather.png"))]
    for town in sorted({e["town"] for r in runs for e in r.episodes}):
        path, n = figures.failure_map(runs, town, out / f"map_{town}.png")
        pictures.append((f"{town}: {n} failures", path))
    sigma = figures.sigma_before_failures(runs, out / "sigma_before_failures.png")
    if sigma is not None:
        pictures.append(("Uncertainty before each failure", sigma))
    rows = episode_rows(runs, out)
    head = ["run", "task", "episode", "weather", "outcome", "route %", "time s", "video"]
    md = ["# Benchmark report", "", f"Runs: {', '.join(f'{r.label} ({r.agent}, {r.path})' for r in runs)}", "",
          "## Table IV: success % [95% CI]", "", *grid, "", "## Episodes", "",
          "| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    md += ["| " + " | ".join(r) + " |" for r in rows]
    (out / "report.md").write_text("\n".join(md) + "\n")
    body = [f"<h1>Benchmark report</h1><p>Runs: {html.escape(', '.join(f'{r.label} ({r.agent})' for r in runs))}</p>",
            "<h2>Table IV: success % [95% CI]</h2>", _md_table_html(grid)]
    for title, path in pictures:
        body.append(f"<h2>{html.escape(title)}</h2><img src='{html.escape(path.name)}' alt='{html.escape(title)}'>")
    body.append("<h2>Episodes</h2><table><tr>" + "".join(f"<th>{h}</th>" for h in head) + "</tr>")
    for r in rows:
        cells = [html.escape(c) for c in r[:-1]]
        cls = "" if r[4] == Outcome.SUCCESS else " class='fail'"
        link = f"<a href='{html.escape(r[-1])}'>mp4</a>" if r[-1] else ""
        body.append(f"<tr{cls}>" + "".join(f"<td>{c}</td>" for c in cells) + f"<td>{link}</td></tr>")
    body.append("</table>")
    page = out / "index.html"
    page.write_text("<!doctype html><html><head><meta charset='utf-8'><title>vtg_gym benchmark report</title>"
                    f"<style>{STYLE}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")
    return page


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m vtg_gym.report", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", metavar="RUN_DIR", help="benchmark output directories (--out of each run)")
    p.add_argument("--out", required=True, metavar="REPORT_DIR", help="where index.html, report.md and the PNGs go")
    args = p.parse_args(argv)
    try:
        runs = load_runs(args.runs)
        page = write_report(runs, args.out)
    except (ValueError, ImportError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {page} ({sum(len(r.episodes) for r in runs)} episodes of {len(runs)} runs)")
    return 0
