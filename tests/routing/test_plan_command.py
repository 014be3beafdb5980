"""`taxitest plan`: JSON output and one-line errors with exit code 2."""

import json

import pytest

from taxitest.cli import main


def test_plan_json(capsys):
    assert main(["plan", "KLAF", "--from", "Purdue University Hangar 1", "--to", "10", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["nodes"][0] and out["length_m"] > 0 and out["turn_radius_m"] == 12.0
    assert max(out["turn_angles_deg"]) <= 120 and out["names"][-1] == "RWY 10"
    assert "undirected_length_m" in out and "why" in out


@pytest.mark.parametrize("argv,needle", [
    (["--from", "Hangar 99", "--to", "10"], "no node named 'Hangar 99'"),
    (["--from", "Hangar 01", "--to", "10", "--aircraft", "a380"], "unknown aircraft 'a380'"),
    (["--from", "Hangar 01", "--to", "10", "--turn-radius", "12"], "go together"),
    (["--from", "FBO Purdue Aviation 02", "--to", "10"], "no feasible route from 'FBO Purdue Aviation 02' to '10'"),
    (["--from", "Hangar 05", "--to", "28", "--plot", "route.xyz"], "--plot route.xyz: extension .xyz; expected one of"),
    (["--from", "Hangar 05", "--to", "28", "--plot", "route"], "--plot route: no extension; expected one of"),
    (["--from", "Hangar 05", "--to", "28", "--allow-runway", "99/99"],
     "KLAF: no runway '99/99' to allow (--allow-runway, route.allow_runways); the runways are 05/23, 10/28"),
    (["--from", "Hangar 05", "--to", "28L"],
     "KLAF: no runway end or node named '28L'; the runway ends are 05, 23, 10, 28"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, needle):
    assert main(["plan", "KLAF", *argv]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("taxitest: warning:")]
    assert len(err) == 1 and needle in err[0]


def test_a_bare_number_is_the_runway_end_and_the_warning_says_how_to_name_the_node(capsys):
    assert main(["plan", "KLAF", "--from", "Hangar 05", "--to", "28", "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["names"][-1] == "RWY 28"
    assert captured.err == ("taxitest: warning: KLAF: '28' is taken as runway end 28 (node 'RWY 28'); "
                            "for node 'A1' (id 28) write 'id:28'\n")
    assert main(["plan", "KLAF", "--from", "Hangar 05", "--to", "id:28", "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["nodes"][-1] == "28" and captured.err == ""


def test_plot_with_a_known_extension_is_written(tmp_path, capsys):
    out = tmp_path / "route.svg"
    assert main(["plan", "KLAF", "--from", "Hangar 05", "--to", "RWY 28", "--plot", str(out)]) == 0
    assert out.read_bytes().lstrip().startswith(b"<?xml")
