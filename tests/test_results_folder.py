"""Results folders: one run at a time, and names that cannot point outside results/."""

import pytest

from taxitest.errors import InputError
from taxitest.results_folder import LOCK_NAME, ResultsFolder, default_out_dir, folder_name

HOSTILE_NAMES = ["/", "..", ".", "../x", "../../etc/passwd", "/tmp/abs", "a/../../b", "~", "~root/x", "\\..\\x",
                 "C:\\evil", "x/", "./.", "...", ".hidden", "a\tb", "naïve", "名前", " ", "-rf", "x" * 500,
                 "results/../../x", "%2e%2e%2f", "a:b*c?d"]


@pytest.mark.parametrize("name", HOSTILE_NAMES)
def test_a_name_becomes_one_safe_folder_under_results(name, tmp_path):
    root = tmp_path / "results"
    out = default_out_dir(name, root)
    assert out.parent == root and out.name == folder_name(name)
    assert out.name not in ("", ".", "..") and not out.name.startswith(".") and "/" not in out.name
    assert len(out.name) <= 100 and out.name.isascii()
    assert out.resolve().parent == root.resolve()


def test_plain_names_are_kept():
    assert folder_name("klaf_mpc_crosswind-2.v1") == "klaf_mpc_crosswind-2.v1"


def test_a_second_claim_on_a_folder_fails_with_one_line(tmp_path):
    with ResultsFolder(tmp_path / "out") as first:
        assert (first.path / LOCK_NAME).exists()
        with pytest.raises(InputError) as info:
            with ResultsFolder(tmp_path / "out"):
                pass
        assert "in use by another run" in str(info.value) and "pid" in str(info.value)
    with ResultsFolder(tmp_path / "out"):  # released when the first run ends
        pass


def test_clear_removes_only_what_a_run_writes(tmp_path):
    (tmp_path / "metrics.json").write_text("{}")
    (tmp_path / "notes.txt").write_text("mine")
    with ResultsFolder(tmp_path) as folder:
        folder.clear()
    assert not (tmp_path / "metrics.json").exists() and (tmp_path / "notes.txt").exists()


def test_a_folder_that_cannot_be_made_is_bad_input(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(InputError, match="cannot use as a results folder"):
        with ResultsFolder(tmp_path / "file" / "out"):
            pass
