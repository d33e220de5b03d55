"""Only what ``pyproject.toml`` cannot say: the top-level ``assets/`` folder (town specs, vehicle URDFs)
goes into the wheel as the package data ``vtg_gym/assets/``. Everything else is in ``pyproject.toml``."""

from setuptools import find_packages, setup

#: Folders of data only (no __init__.py), listed so that setuptools ships them as package data.
DATA_PACKAGES = ["vtg_gym.assets", "vtg_gym.assets.towns", "vtg_gym.assets.vehicles", "agents.checkpoints"]

setup(packages=find_packages(include=["vtg_gym*", "agents*"]) + DATA_PACKAGES,
      package_dir={"vtg_gym.assets": "assets"})
