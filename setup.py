"""Only what ``pyproject.toml`` cannot say: the top-level ``assets/`` folder (town specs, vehicle URDFs)
goes into the wheel as the package data ``vtg_gym/assets/``. Everything else is in ``pyproject.toml``."""

from setuptools import find_packages, setup

setup(packages=find_packages(include=["vtg_gym*", "agents*"]) + ["vtg_gym.assets"],
      package_dir={"vtg_gym.assets": "assets"})
