"""Every log.csv column is documented with a unit, in the README and in columns.csv."""

from pathlib import Path

from taxitest.log_columns import COLUMNS, describe, markdown_table, write_columns
from taxitest.recorder import BASE_COLUMNS

README = Path(__file__).resolve().parents[1] / "README.md"


def test_every_base_column_has_a_unit_and_the_readme_shows_the_table():
    assert set(BASE_COLUMNS) <= set(COLUMNS)
    assert all(unit for unit, _ in COLUMNS.values())
    assert markdown_table() in README.read_text(encoding="utf-8")
    assert "phase" in BASE_COLUMNS


def test_columns_csv_fills_in_the_models_units(tmp_path):
    path = write_columns(tmp_path / "columns.csv", ["t", "u_F", "u_tau", "raw_mystery"], ("m/s²", "rad/s²"))
    lines = path.read_text().splitlines()
    assert lines[0] == "column,unit,meaning"
    assert lines[2].startswith("u_F,m/s²,") and lines[3].startswith("u_tau,rad/s²,")
    assert describe("raw_mystery", ("N", "N m")) == ("", "plant value, not documented")
