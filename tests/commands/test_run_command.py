"""`taxitest run` as a user meets it: one line for bad input, exit codes, where the results are."""

import os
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
        ('airport = "KLAF"\n[route]\nfrom = "Purdue University Hangar 99"\nto = "RWY 28"\n',
         ["route", "Hangar 99", "did you mean"]),
        (HANGAR_ROUTE + "[[obstacles]]\nat_sample = 0\noffset = 2.0\n",
         ["obstacles[0]", "from the start", "safe distance"]),
        ('aircraft = "cessna"\n' + HANGAR_ROUTE, ["aircraft", "cessna", "known aircraft"]),
        (HANGAR_ROUTE.replace("KLAF", "KXYZ"), ["airport", "KXYZ"]),
        ('airport = "KLAF"\n[route]\nline = [[9000.0, 0.0], [9100.0, 0.0]]\n',
         ["route.line", "off", "nearest taxiway"]),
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
    text = (f'airport = "KLAF"\naircraft = "{descriptor}"\n[route]\nline = [[-1122.8, 174.5], [-1063.7, 164.1]]\n'
            '[plant]\ntype = "jsbsim"\n')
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


LINE_SCENARIO = ('name = "line"\nairport = "KLAF"\n[route]\nline = [[-1122.8, 174.5], [-1024.3, 157.2]]\n'
                 '[controller]\nobstacle_cbf = false\n[[obstacles]]\nat_distance = 50.0\nsafe_distance = 10.0\n')

ISSUE_8_SETS = [  # the issue's repros that exited 0 or with a traceback; each is now one line, exit 2
    ("obstacles[0].safe_distance=nan", "nan is not a number"), ("controller.w=nan", "nan is not a number"),
    ("goal_tolerance=inf", "not finite"), ("route.line=[[-1122.8, 174.5], [1e12, 0.0]]", "out of range"),
    ("route.decel=inf", "not finite"), ("route.max_lateral_accel=inf", "not finite"),
    ("controller.gamma=nan", "nan"), ("route.line=[[-1122.8, 174.5], [-1122.79, 174.5]]", "0.01 m long"),
    ("route.line=[[true, 174.5], [-1024.3, 157.2]]", "boolean"), ("obstacles[0].velocity=[1e6, 0.0]", "out of range"),
    ("controller.rate_hz=nan", "nan"), ("controller.alpha_ref=[nan, 10.0]", "nan"),
    ("controller.q_diag=[nan, 1, 1, 1, 1, 1]", "nan"), ("controller.r_diag=[1, nan]", "nan"),
    ("controller.observer_gain=nan", "nan"), ("controller.horizon=" + "[" * 600 + "]" * 600, "nest 600 deep"),
    ("controller.horizon=abc", "expected an integer"),
    ("obstacles=[" + ", ".join("{xy = [0.0, %d.0]}" % i for i in range(1000)) + "]", "1000 obstacles are too many"),
]


@pytest.mark.parametrize("item, words", ISSUE_8_SETS, ids=[i[:40] for i, _ in ISSUE_8_SETS])
def test_issue_8_repros_are_one_line_naming_the_set_flag(tmp_path, capsys, item, words):
    path = tmp_path / "s.toml"
    path.write_text(LINE_SCENARIO)
    assert main(["run", str(path), "--check", "--set", item]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"taxitest: error: --set {item[:30]}") and words in err[0], err


@pytest.mark.parametrize("content, words", [
    (b'airport = "KLAF"\nname = "\xff"\n', "not UTF-8"),
    (b"v = " + b"[" * 5000 + b"]" * 5000 + b"\n", "nest 5000 deep"),
    (b"[route]\nline = [[-1122.8, 174.5], [-1024.3, 157.2]]\n", "key airport: missing"),
])
def test_bad_files_are_one_line(tmp_path, capsys, content, words):
    path = tmp_path / "s.toml"
    path.write_bytes(content)
    assert main(["run", str(path), "--check"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err


def test_a_fifo_or_device_is_refused_at_once(tmp_path, capsys):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    for target in (fifo, "/dev/zero"):
        assert main(["run", str(target)]) == 2
        assert "not a regular file" in capsys.readouterr().err


def test_ipopt_without_casadi_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    """CasADi is an optional extra: a scenario asking for IPOPT without it is bad input, not a traceback,
    and nothing is run or logged. The missing package is simulated (None in sys.modules)."""
    monkeypatch.setitem(sys.modules, "casadi", None)
    monkeypatch.delitem(sys.modules, "taxitest.control.nonlinear_mpc_cbf", raising=False)
    path = tmp_path / "s.toml"
    path.write_text('airport = "KLAF"\n[route]\nline = [[-1122.8, 174.5], [-1063.7, 164.1]]\n')
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--set", 'controller.solver="ipopt"']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith('taxitest: error: --set controller.solver="ipopt": key controller.solver: ')  # the flag
    assert "CasADi" in err[0] and ".[nlp]" in err[0]
    assert not (out / "log.csv").exists() and not (out / "metrics.json").exists()
