"""Assets are packaged, and the vehicle URDFs match their specs."""

import subprocess
import sys
import zipfile

import pytest

from vtg_gym.vehicles.spec import VEHICLES
from vtg_gym.vehicles.urdf import urdf_path, vehicle_urdf


@pytest.mark.parametrize("name", sorted(VEHICLES))
def test_committed_urdf_matches_its_spec(name):
    spec = VEHICLES[name]
    assert urdf_path(spec).read_text() == vehicle_urdf(spec), "run `python -m vtg_gym.vehicles.urdf`"


def test_wheel_contains_assets(tmp_path):
    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(root), "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(tmp_path)], check=True)
    wheel = next(tmp_path.glob("vtg_gym-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for needed in ("vtg_gym/assets/towns/Town01.json", "vtg_gym/assets/towns/Town02.json",
                   "vtg_gym/assets/vehicles/car.urdf", "vtg_gym/assets/vehicles/motorcycle.urdf"):
        assert needed in names
