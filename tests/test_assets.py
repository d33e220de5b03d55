"""Assets are packaged, and the vehicle URDFs match their specs."""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from vtg_gym.vehicles.spec import VEHICLES
from vtg_gym.vehicles.urdf import urdf_path, vehicle_urdf


@pytest.mark.parametrize("name", sorted(VEHICLES))
def test_committed_urdf_matches_its_spec(name):
    spec = VEHICLES[name]
    assert urdf_path(spec).read_text() == vehicle_urdf(spec), "run `python -m vtg_gym.tools.write_urdfs`"


def test_the_checkout_keeps_its_assets_at_the_top_level():
    from vtg_gym.assets_path import ASSETS_DIR

    root = Path(__file__).resolve().parents[1]
    assert ASSETS_DIR == root / "assets" and not (root / "vtg_gym" / "assets").exists()


def _source_copy(root: Path, dest: Path) -> Path:
    """The project's files as a fresh clone has them (git's tracked and not-ignored files; without git,
    the tree less build outputs): a build in the checkout itself would also pick up files listed by
    an earlier build's ``*.egg-info`` or left in ``build/``, and pass with a packaging config that
    ships nothing."""
    try:
        listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=root,
                                check=True, capture_output=True).stdout.decode().split("\0")
    except (OSError, subprocess.CalledProcessError):
        shutil.copytree(root, dest, ignore=shutil.ignore_patterns("build", "*.egg-info", ".venv", ".git", "__pycache__"))
        return dest
    for name in filter(None, listed):
        if (root / name).is_file():  # a deleted file git still tracks is skipped
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(root / name, dest / name)
    return dest


def test_a_wheel_installed_outside_the_checkout_finds_its_assets(tmp_path):
    """The top-level assets/ goes into the wheel as vtg_gym/assets/ (setup.py), and an install of that
    wheel, imported from elsewhere, reads its own copy: a town loads, a vehicle URDF is there, the
    released checkpoints are found (``--agent vtgnet``'s default). The license file goes in too."""
    root = _source_copy(Path(__file__).resolve().parents[1], tmp_path / "src")
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(root), "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(tmp_path / "dist")], check=True, capture_output=True)
    wheel = next((tmp_path / "dist").glob("vtg_gym-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for needed in ("vtg_gym/assets/towns/Town01.json", "vtg_gym/assets/towns/Town02.json",
                   "vtg_gym/assets/vehicles/car.urdf", "vtg_gym/assets/vehicles/motorcycle.urdf",
                   *(f"agents/checkpoints/{name}.pt" for name in ("vtgnet", "cilrs", "cilrs_pp", "frame_planner", "hazard_net"))):
        assert needed in names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names), "the wheel ships the MIT license"
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "-q", "--target", str(site),
                    str(wheel)], check=True, capture_output=True)
    probe = ("import vtg_gym, vtg_gym.assets_path as a; from vtg_gym.town import available_towns, load_town; "
             "from vtg_gym.vehicles.spec import VEHICLES; from vtg_gym.vehicles.urdf import urdf_path; "
             "print(vtg_gym.__file__); print(a.ASSETS_DIR); print(available_towns()); "
             "print(len(load_town('Town02').graph.lanes) > 0, all(urdf_path(s).is_file() for s in VEHICLES.values())); "
             "from agents.release import RELEASED, released; print(released('vtgnet').parent, len(RELEASED))")
    env = {**os.environ, "PYTHONPATH": str(site)}
    out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=env, check=True, capture_output=True,
                         text=True).stdout.split("\n")
    assert out[0].startswith(str(site)) and out[1] == str(site / "vtg_gym" / "assets"), out
    assert out[2] == "['Town01', 'Town02']" and out[3] == "True True", out
    assert out[4] == f"{site / 'agents' / 'checkpoints'} 5", out
