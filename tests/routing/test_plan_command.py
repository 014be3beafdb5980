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
    (["--from", "Ship_Rmp", "--to", "10"], "no feasible route from 'Ship_Rmp' to '10'"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, needle):
    assert main(["plan", "KLAF", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1
