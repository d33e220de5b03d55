"""Rewrite the vehicle URDFs in ``assets/vehicles`` from their ``VehicleSpec``
(``vtg_gym.vehicles.urdf``): run after changing a spec; ``tests/test_assets.py`` checks they are in sync.

    python -m vtg_gym.tools.write_urdfs
"""

from __future__ import annotations

import argparse

from vtg_gym.vehicles.urdf import write_all


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m vtg_gym.tools.write_urdfs",
                                     description="Rewrite the vehicle URDFs in assets/vehicles from their "
                                                 "VehicleSpec (run after changing a spec).")
    parser.parse_args(argv)
    for p in write_all():
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
