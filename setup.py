"""Packaging beyond pyproject.toml: the top-level folders airports/ and aircraft/ are installed as the
packages taxitest.bundled.airports and taxitest.bundled.aircraft (package data found with
importlib.resources), while they stay where people see and edit them. pyproject.toml cannot say this:
its package discovery does not combine with a package_dir mapping of subpackages."""

from setuptools import find_namespace_packages, find_packages, setup

BUNDLED = {"taxitest.bundled.airports": "airports", "taxitest.bundled.aircraft": "aircraft"}
# Each data subfolder (aircraft/jsbsim/737, ...) is listed as a package too, as setuptools asks of data folders.
DATA_FOLDERS = [
    f"{package}.{sub}" for package, folder in BUNDLED.items() for sub in find_namespace_packages(where=folder)
]

setup(
    packages=find_packages(include=["taxitest*"]) + list(BUNDLED) + DATA_FOLDERS,
    package_dir=BUNDLED,
    package_data={package: ["*.toml", "*.geojson", "*.md", "*.xml"] for package in [*BUNDLED, *DATA_FOLDERS]},
)
