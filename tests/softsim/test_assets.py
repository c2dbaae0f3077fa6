"""The SoftRobots files ship inside the package, unchanged, with their licence and provenance."""
import hashlib
import re
from pathlib import Path

import pytest

import softsim
from softsim.assets import PACKAGE_ASSETS, SOFTROBOTS_FILES, softrobots_asset
from softsim.errors import SoftsimError

PACKAGE = Path(softsim.__file__).resolve().parent


@pytest.mark.parametrize("name", SOFTROBOTS_FILES)
def test_every_asset_resolves_inside_the_package_with_its_recorded_hash(name, monkeypatch):
    monkeypatch.delenv("SOFTSIM_SOFTROBOTS_ASSETS", raising=False)
    path = softrobots_asset(name)
    assert path.resolve().is_relative_to(PACKAGE)
    table = (PACKAGE_ASSETS / "README.md").read_text()
    row = re.search(rf"^\| {re.escape(name)} \| .* \| (\d+) \| ([0-9a-f]{{64}}) \|$", table, re.M)
    assert row, f"{name} has no provenance row in the README"
    assert path.stat().st_size == int(row.group(1))
    assert hashlib.sha256(path.read_bytes()).hexdigest() == row.group(2)


def test_the_licence_ships_with_the_files():
    assert "GNU LESSER GENERAL PUBLIC LICENSE" in (PACKAGE_ASSETS / "LICENSE-SoftRobots-LGPL-3.0.txt").read_text()
    assert "SofaDefrost/SoftRobots" in (PACKAGE_ASSETS / "README.md").read_text()


def test_the_environment_variable_takes_precedence(tmp_path, monkeypatch):
    (tmp_path / "finger.vtk").write_bytes(b"mine")
    monkeypatch.setenv("SOFTSIM_SOFTROBOTS_ASSETS", str(tmp_path))
    assert softrobots_asset("finger.vtk") == tmp_path / "finger.vtk"
    assert softrobots_asset("trunk.stl").resolve().is_relative_to(PACKAGE)  # not there: the package's


def test_an_unknown_asset_is_a_clear_error():
    with pytest.raises(SoftsimError, match=r"SoftRobots asset 'gripper.stl' not found .*shipped files: finger.vtk"):
        softrobots_asset("gripper.stl")


def test_package_data_patterns_cover_every_data_file():
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    config = tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text())
    patterns = config["tool"]["setuptools"]["package-data"]["softsim"]
    covered = {p for pattern in patterns for p in PACKAGE.glob(pattern) if p.is_file()}
    files = {p for p in (PACKAGE / "data").rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    assert files and files <= covered, sorted(str(p.relative_to(PACKAGE)) for p in files - covered)
