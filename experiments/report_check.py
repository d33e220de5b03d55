"""Open a benchmark report in a real headless browser, as a person would, and check it.

    python -m experiments.report_check runs/report --screenshot experiments/results/report/screenshot.png

It needs Chromium (Debian: ``apt-get install chromium``; ``--browser PATH`` for another build). The
check, in order:

1. every local link and picture of ``index.html`` (``src=``, ``href=``: the PNGs, the videos) is a file;
2. the page is loaded in the browser inside a small harness page (``--allow-file-access-from-files``)
   that, once it has loaded, reports each picture the browser could not decode (``naturalWidth`` 0)
   and any console error or uncaught exception on the page;
3. a screenshot of the page is taken (``--screenshot``; ``--width`` x ``--height`` px).

It prints what it found and exits 1 if anything is broken, 0 if the page is clean, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
MARK = "REPORT_CHECK "  #: the harness's console lines start with this
HARNESS = """<!doctype html><html><body>
<iframe id="page" src="{src}" style="width:1200px;height:800px"></iframe>
<script>
const frame = document.getElementById("page");
frame.onload = () => {{
  const doc = frame.contentDocument, win = frame.contentWindow;
  const out = {{pictures: 0, broken: [], errors: window.__errors || []}};
  for (const img of doc.images) {{
    out.pictures += 1;
    if (!img.complete || img.naturalWidth === 0) out.broken.push(img.getAttribute("src"));
  }}
  console.log("{mark}" + JSON.stringify(out));
}};
</script></body></html>"""
#: Prepended to the page's own <head> in the copy the harness loads: it records the page's errors.
TRAP = """<script>window.parent.__errors = window.parent.__errors || [];
window.addEventListener("error", e => window.parent.__errors.push(String(e.message || e.target.src || e)), true);
const _err = console.error; console.error = (...a) => {{ window.parent.__errors.push(a.join(" ")); _err(...a); }};
</script>"""


class _Links(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for name, value in attrs:
            if name in ("src", "href") and value:
                self.links.append(value)


def local_links(page: Path) -> list[str]:
    """The page's ``src``/``href`` targets that are files next to it (not web links or anchors)."""
    parser = _Links()
    parser.feed(page.read_text())
    return [v for v in parser.links if not urlparse(v).scheme and not v.startswith("#")]


def find_browser(name: str | None) -> str:
    for candidate in ([name] if name else BROWSERS):
        path = shutil.which(candidate) if candidate else None
        if path:
            return path
    raise FileNotFoundError(f"no headless browser found (tried {', '.join([name] if name else BROWSERS)}); "
                            "install Chromium (Debian: apt-get install chromium) or pass --browser PATH")


def _run_browser(browser: str, args: list[str], url: str, timeout_s: float) -> str:
    cmd = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--enable-logging=stderr",
           "--v=0", "--allow-file-access-from-files", "--virtual-time-budget=5000", *args, url]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    return proc.stderr


def check_report(folder: Path, browser: str, screenshot: Path | None, width: int, height: int,
                 timeout_s: float = 120.0) -> dict:
    """The check of the module docstring; returns what was found (``ok``: nothing broken)."""
    page = folder / "index.html"
    links = local_links(page)
    missing = [v for v in links if not (folder / unquote(v)).is_file()]
    with tempfile.TemporaryDirectory(prefix="report_check_") as tmp:
        # The copy with the error trap sits in the report folder, so its relative links resolve.
        trapped = folder / ".report_check_page.html"
        text = page.read_text()
        trapped.write_text(text.replace("<head>", "<head>" + TRAP, 1) if "<head>" in text else TRAP + text)
        harness = Path(tmp) / "harness.html"
        harness.write_text(HARNESS.format(src=trapped.resolve().as_uri(), mark=MARK))
        try:
            log = _run_browser(browser, [], harness.as_uri(), timeout_s)
        finally:
            trapped.unlink(missing_ok=True)
    found = [json.loads(line.split(MARK, 1)[1].rsplit("\", source", 1)[0])
             for line in log.splitlines() if MARK in line]
    if not found:
        raise RuntimeError(f"the browser did not report on the page (its log ends: {log[-500:]!r})")
    result = {"links": len(links), "missing": missing, **found[-1]}
    if screenshot is not None:
        screenshot.parent.mkdir(parents=True, exist_ok=True)
        _run_browser(browser, [f"--screenshot={screenshot.resolve()}", f"--window-size={width},{height}"],
                     page.resolve().as_uri(), timeout_s)
        result["screenshot"] = str(screenshot) if screenshot.is_file() else None
    result["ok"] = not (result["missing"] or result["broken"] or result["errors"]) and (
        screenshot is None or result["screenshot"] is not None)
    return result


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m experiments.report_check", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("report", help="a folder written by python -m vtg_gym.report (holds index.html)")
    p.add_argument("--screenshot", default=None, metavar="PNG", help="write a screenshot of the page here")
    p.add_argument("--width", type=int, default=1200, help="screenshot width [px]")
    p.add_argument("--height", type=int, default=2000, help="screenshot height [px]")
    p.add_argument("--browser", default=None, metavar="PATH", help=f"the browser (default: the first of {BROWSERS})")
    args = p.parse_args(argv)
    folder = Path(args.report)
    try:
        if not (folder / "index.html").is_file():
            raise ValueError(f"{folder} has no index.html: pass a folder written by python -m vtg_gym.report")
        if args.width < 100 or args.height < 100:
            raise ValueError(f"--width and --height must be >= 100 px, got {args.width} x {args.height}")
        browser = find_browser(args.browser)
    except (ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    result = check_report(folder, browser, Path(args.screenshot) if args.screenshot else None, args.width, args.height)
    print(f"{folder / 'index.html'}: {result['links']} local links ({len(result['missing'])} missing), "
          f"{result['pictures']} pictures ({len(result['broken'])} broken), {len(result['errors'])} page errors"
          + (f"; screenshot {result['screenshot']}" if args.screenshot else ""))
    for kind in ("missing", "broken", "errors"):
        for item in result[kind]:
            print(f"  {kind}: {item}")
    return 0 if result["ok"] else 1


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
