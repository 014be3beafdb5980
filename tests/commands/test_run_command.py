"""`taxitest run` as a user meets it: one line for bad input, exit codes, where the results are."""

import subprocess
import sys
from pathlib import Path

import pytest

from taxitest.cli import main

HANGAR_ROUTE = 'airport = "KLAF"\n[route]\nfrom = "Purdue University Hangar 1"\nto = "RWY 28"\n'


def _run(tmp_path, text: str, *args):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return subprocess.run(
        [sys.executable, "-m", "taxitest", "run", str(path), "--out", str(tmp_path / "out"), *args],
        capture_output=True, text=True, timeout=300,
    )


@pytest.mark.parametrize(
    "text, words",
    [
        (HANGAR_ROUTE + "sped = 3.0\n", ["route.sped", "'speed'"]),
        (HANGAR_ROUTE + "[controller]\nhorizon = 2.5\n", ["controller.horizon", "integer"]),
        (HANGAR_ROUTE + "[controller]\nw = -3.0\n", ["controller.w", "out of range"]),
        ('airport = "KLAF"\n[route]\nfrom = "Purdue University Hangar 99"\nto = "RWY 28"\n', ["route", "Hangar 99", "did you mean"]),
        (HANGAR_ROUTE + "[[obstacles]]\nat_sample = 0\noffset = 2.0\n", ["obstacles[0]", "from the start", "safe distance"]),
        ('aircraft = "cessna"\n' + HANGAR_ROUTE, ["aircraft", "cessna", "known aircraft"]),
        (HANGAR_ROUTE.replace("KLAF", "KXYZ"), ["airport", "KXYZ"]),
        ('airport = "KLAF"\n[route]\nline = [[9000.0, 0.0], [9100.0, 0.0]]\n', ["route.line", "off", "nearest taxiway"]),
        (HANGAR_ROUTE + "[model]\nmass = 0.0\n", ["model.mass", "out of range"]),
        (HANGAR_ROUTE + "[model]\nforce_min = 9.0\n", ["model", "force_min", "below"]),
        (HANGAR_ROUTE + "[controller]\nr_diag = [0.0, 1000.0]\n", ["controller.r_diag", "positive"]),
    ],
)
def test_bad_scenarios_give_one_line_and_exit_2(tmp_path, text, words):
    result = _run(tmp_path, text)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    assert str(tmp_path / "s.toml") in lines[0]
    for word in words:
        assert word in lines[0], (word, lines[0])


def test_unknown_override_key_is_bad_input(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(HANGAR_ROUTE)
    assert main(["run", str(path), "--set", "controller.horizn=3"]) == 2
    assert "controller.horizn" in capsys.readouterr().err


def test_missing_scenario_file(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.toml")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_jsbsim_model_that_fails_to_load_is_bad_input(tmp_path):
    c172p = (Path(__file__).resolve().parents[2] / "aircraft" / "c172p.toml").read_text()
    descriptor = tmp_path / "ghost.toml"
    descriptor.write_text(c172p.replace('jsbsim_model = "c172p"', 'jsbsim_model = "no_such_model"'))
    text = f'airport = "KLAF"\naircraft = "{descriptor}"\n[route]\nline = [[-1122.8, 174.5], [-1063.7, 164.1]]\n[plant]\ntype = "jsbsim"\n'
    result = _run(tmp_path, text)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    assert "no_such_model" in lines[0]


def test_results_folder_that_cannot_be_made_is_one_line(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(HANGAR_ROUTE)
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert main(["run", str(path), "--out", str(blocker / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(blocker) in err[0]
