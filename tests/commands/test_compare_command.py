"""`taxitest compare`: a figure path matplotlib cannot write is bad input before any work is done."""

from taxitest.cli import main


def test_unknown_figure_format_is_one_line_exit_2(tmp_path, capsys):
    assert main(["compare", str(tmp_path), "--out", str(tmp_path / "fig.xyz")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and ".xyz is not a figure format" in err[0] and ".png" in err[0]
