"""`taxitest mismatch`: one scenario on both plants, a table and an overlay figure."""

import pytest

from taxitest.cli import main

SCENARIO = (
    'name = "mismatch_line"\nairport = "KLAF"\naircraft = "c172p"\n'
    "[route]\nline = [[-1122.8, 174.5], [-1063.7, 164.1]]\nspeed = 3.0\nstop_at_end = true\ndecel = 0.5\n"
    "[output]\nplots = false\n"
)


@pytest.mark.jsbsim
def test_mismatch_runs_both_plants_and_writes_table_and_figure(tmp_path, capsys, monkeypatch):
    import taxitest.recorder

    def no_reread(path):
        raise AssertionError(f"{path} read back after its run")

    monkeypatch.setattr(taxitest.recorder, "read_log", no_reread)  # the figure is drawn from the runs' own logs
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO)
    code = main(["mismatch", str(path), "--out", str(tmp_path / "out")])
    text = capsys.readouterr().out
    table = (tmp_path / "out" / "mismatch.md").read_text()
    assert "mismatch_line / unicycle" in table and "mismatch_line / jsbsim" in table
    assert (tmp_path / "out" / "mismatch_line" / "mismatch.png").stat().st_size > 0
    for plant in ("unicycle", "jsbsim"):
        assert (tmp_path / "out" / "mismatch_line" / plant / "log.csv").exists()
        assert f"mismatch_line on {plant}: reached_goal" in text
    assert code == 0


def test_batch_refuses_two_scenarios_with_one_name(tmp_path, capsys):
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "same.toml").write_text(
            'airport = "KLAF"\n[route]\nline = [[-1122.8, 174.5], [-1100.0, 170.5]]\n[output]\nplots = false\n'
        )
    same = [str(tmp_path / folder / "same.toml") for folder in ("a", "b")]
    code = main(["batch", *same, "--out", str(tmp_path / "out")])
    assert code == 2
    assert "key name: 'same' is also the name of" in capsys.readouterr().err
