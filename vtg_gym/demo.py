"""The Quickstart demo: build both towns, drive a short episode and write pictures of the world.

    python -m vtg_gym.demo [--out demo_out]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from vtg_gym.pictures import write_pictures


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("demo_out"), help="output directory (default: demo_out)")
    args = ap.parse_args(argv)
    t = time.perf_counter()
    for path in write_pictures(args.out / "pictures", ["Town01", "Town02"], seed=0):
        print(f"wrote {path}")
    print(f"demo finished in {time.perf_counter() - t:.1f} s")


if __name__ == "__main__":
    main()
