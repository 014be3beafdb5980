"""Where a named airport or aircraft is found: the working folder, then TAXITEST_PATH, then the bundled ones.

Each folder of the search path (the working folder, then every entry of the TAXITEST_PATH environment
variable, a list separated like PATH) is looked into directly and in its `airports/` or `aircraft/`
subfolder: `taxitest plan EGLL` finds ./EGLL.geojson, ./airports/EGLL.geojson, $DIR/EGLL.geojson, ...
before the package's own files. The bundled files are package data (importlib.resources): in the
repository they are the top-level folders airports/ and aircraft/, which pyproject/setup.py map to
the packages taxitest.bundled.airports and taxitest.bundled.aircraft.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from taxitest.errors import InputError

ENV_VAR = "TAXITEST_PATH"
KINDS = ("airports", "aircraft")


def user_folders() -> list[Path]:
    """The working folder, then the TAXITEST_PATH entries, in search order (entries that are not folders are kept:
    the not-found message lists them)."""
    entries = [e for e in os.environ.get(ENV_VAR, "").split(os.pathsep) if e.strip()]
    return [Path.cwd()] + [Path(e).expanduser() for e in entries]


def bundled_folder(kind: str) -> Path:
    """The package's own folder of airports or aircraft (a real folder: wheels install unzipped)."""
    if kind not in KINDS:
        raise ValueError(f"kind {kind!r}; expected one of {KINDS}")
    try:
        return Path(str(resources.files(f"taxitest.bundled.{kind}")))
    except ModuleNotFoundError:  # a source tree on PYTHONPATH that was never installed
        raise InputError(
            f"the bundled {kind} are not installed (taxitest.bundled.{kind}); install the package: "
            "pip install -e . (or make test)"
        ) from None


def installed_roots() -> list[Path]:
    """The site-packages folders of this environment (where an installed, not editable, package lives)."""
    import sysconfig

    return [Path(sysconfig.get_paths()[key]).resolve() for key in ("purelib", "platlib")]


def is_installed_copy(path: Path, kind: str) -> bool:
    """Whether path is one of the bundled files of a package installed into site-packages (a wheel), which
    the package manager owns, rather than the checkout's own folder (an editable install)."""
    path, bundled = Path(path).resolve(), bundled_folder(kind).resolve()
    return path.is_relative_to(bundled) and any(bundled.is_relative_to(root) for root in installed_roots())


def search_folders(kind: str) -> list[Path]:
    """Every folder searched for a named airport or aircraft, in order."""
    folders = []
    for base in user_folders():
        folders += [base, base / kind]
    return folders + [bundled_folder(kind)]


def find_named(name: str, kind: str, suffix: str) -> Path | None:
    """The first NAME<suffix> (as written, then upper case) on the search path; None when there is none."""
    spellings = dict.fromkeys([name, name.upper()])
    for folder in search_folders(kind):
        for spelling in spellings:
            candidate = folder / f"{spelling}{suffix}"
            if candidate.is_file():
                return candidate
    return None


def known_names(kind: str, suffix: str, marker: bytes = b"") -> list[str]:
    """The names found on the search path (for 'did you mean' hints): files whose first 4 KiB hold marker."""
    names = set()
    for folder in search_folders(kind):
        if not folder.is_dir():
            continue
        for p in folder.glob(f"*{suffix}"):
            if p.is_file() and (not marker or marker in _head(p)):
                names.add(p.name[: -len(suffix)])
    return sorted(names)


def _head(path: Path) -> bytes:
    try:
        with open(path, "rb") as f:
            return f.read(4096)
    except OSError:
        return b""


def searched(kind: str) -> str:
    """The search path as one short phrase for error messages."""
    env = f"${ENV_VAR}" if os.environ.get(ENV_VAR, "").strip() else f"${ENV_VAR} (unset)"
    return f"the working folder, {env} and the bundled {kind}"
