"""`calibrate NAME --write` from a wheel would rewrite a file inside site-packages (the package manager's,
shared by every user of the environment): it is refused with one line that says what to do instead."""

import shutil

import taxitest.resources
from taxitest.cli import main
from taxitest.resources import bundled_folder


def test_calibrate_write_refuses_the_installed_packages_own_descriptor(tmp_path, monkeypatch, capsys):
    site = tmp_path / "site-packages"
    installed = site / "taxitest" / "bundled" / "aircraft"
    installed.mkdir(parents=True)
    shutil.copy2(bundled_folder("aircraft") / "c172p.toml", installed / "c172p.toml")
    before = (installed / "c172p.toml").read_bytes()
    monkeypatch.setattr(taxitest.resources, "bundled_folder", lambda kind: installed if kind == "aircraft" else None)
    monkeypatch.setattr(taxitest.resources, "installed_roots", lambda: [site.resolve()])
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    monkeypatch.delenv("TAXITEST_PATH", raising=False)
    assert main(["calibrate", "c172p", "--write"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "installed package's own copy of c172p" in err[0] and "./aircraft/c172p.toml" in err[0]
    assert (installed / "c172p.toml").read_bytes() == before and not (work / "results").exists()


def test_the_checkouts_descriptor_is_not_an_installed_copy():
    from taxitest.resources import is_installed_copy

    assert not is_installed_copy(bundled_folder("aircraft") / "c172p.toml", "aircraft")  # an editable install
