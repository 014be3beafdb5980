"""Named airports and aircraft: the working folder, then TAXITEST_PATH, then the bundled package data."""

import os
from pathlib import Path

import pytest

from taxitest.aircraft import available, jsbsim_model_root, load_aircraft
from taxitest.airport import load_airport
from taxitest.errors import InputError
from taxitest.resources import ENV_VAR, bundled_folder, search_folders


def ktst_file(folder: Path, name: str) -> Path:
    """The bundled KLAF file with its code changed to KTST, written as folder/name."""
    text = (bundled_folder("airports") / "KLAF.geojson").read_text(encoding="utf-8")
    path = folder / name
    path.write_text(text.replace('"icao": "KLAF"', '"icao": "KTST"', 1), encoding="utf-8")
    return path


def descriptor(folder: Path, name: str, model: str = "") -> Path:
    """A copy of the bundled unicycle descriptor named `name` (jsbsim_model = model)."""
    text = (bundled_folder("aircraft") / "unicycle.toml").read_text()
    text = text.replace('name = "unicycle"', f'name = "{name}"')
    if model:
        text = text.replace('jsbsim_model = ""', f'jsbsim_model = "{model}"')
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.toml"
    path.write_text(text)
    return path


@pytest.fixture
def elsewhere(tmp_path, monkeypatch):
    """An empty working folder outside the repository and no TAXITEST_PATH."""
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    monkeypatch.delenv(ENV_VAR, raising=False)
    return work


def test_bundled_files_are_package_data():
    assert (bundled_folder("airports") / "KLAF.geojson").is_file()
    for name in ("unicycle.toml", "c172p.toml", "737.toml", "jsbsim/737/737.xml", "jsbsim/c172p/c172p.xml"):
        assert (bundled_folder("aircraft") / name).is_file()


def test_working_folder_then_taxitest_path_then_bundled(elsewhere, tmp_path, monkeypatch):
    assert load_airport("KLAF").icao == "KLAF"  # nothing shadows the bundled file yet
    first, second = tmp_path / "first", tmp_path / "second"
    first.mkdir()
    (second / "airports").mkdir(parents=True)
    ktst_file(second / "airports", "KLAF.geojson")  # shadows the bundled KLAF
    ktst_file(first, "EXTRA.geojson")
    monkeypatch.setenv(ENV_VAR, os.pathsep.join([str(first), "", str(second)]))
    assert load_airport("KLAF").icao == "KTST"
    assert load_airport("extra").icao == "KTST"  # names are upper-cased as airport codes are
    ktst_file(elsewhere, "KLAF.geojson")
    assert search_folders("airports")[:2] == [elsewhere, elsewhere / "airports"]
    assert load_airport("KLAF").sources == load_airport(str(elsewhere / "KLAF.geojson")).sources
    monkeypatch.delenv(ENV_VAR)
    (elsewhere / "KLAF.geojson").unlink()
    assert load_airport("KLAF").icao == "KLAF"


def test_unknown_airport_lists_where_it_looked(elsewhere, monkeypatch):
    with pytest.raises(InputError) as info:
        load_airport("KXYZ")
    message = str(info.value)
    assert "no KXYZ.geojson in the working folder, $TAXITEST_PATH (unset) and the bundled airports" in message
    assert "the airports are EGLL, KLAF" in message  # the bundled ones


def test_aircraft_descriptors_follow_the_same_path(elsewhere, tmp_path, monkeypatch):
    assert load_aircraft("unicycle").path == bundled_folder("aircraft") / "unicycle.toml"
    extra = tmp_path / "extra"
    descriptor(extra / "aircraft", "towbar")
    monkeypatch.setenv(ENV_VAR, str(extra))
    assert load_aircraft("towbar").name == "towbar" and "towbar" in available()
    descriptor(elsewhere, "unicycle")  # the working folder's own unicycle wins
    assert load_aircraft("unicycle").path == elsewhere / "unicycle.toml"
    (elsewhere / "pyproject.toml").write_text("[project]\n")  # not a descriptor: not offered
    assert "pyproject" not in available()
    with pytest.raises(InputError, match=r"unknown aircraft 'towbarr': no towbarr.toml in the working folder, "
                                         r"\$TAXITEST_PATH and the bundled aircraft; did you mean 'towbar'\?"):
        load_aircraft("towbarr")


def test_jsbsim_models_beside_a_descriptor_then_bundled(elsewhere, tmp_path):
    path = descriptor(tmp_path / "mine", "mine", model="mine")
    assert jsbsim_model_root("mine", path) is None  # no model: JSBSim's own aircraft folder is used
    (tmp_path / "mine" / "jsbsim" / "mine").mkdir(parents=True)
    (tmp_path / "mine" / "jsbsim" / "mine" / "mine.xml").write_text("<fdm_config/>")
    assert jsbsim_model_root("mine", path) == tmp_path / "mine" / "jsbsim"
    assert jsbsim_model_root("737") == bundled_folder("aircraft") / "jsbsim"
