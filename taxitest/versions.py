"""Installed package versions, as importlib.metadata.version finds them, read from the metadata's header only.

metadata.version parses a distribution's whole METADATA file with the email parser, long description
included (about 5 ms for scipy's); a run asks for nine versions (its provenance, the cache keys). The
distribution is found exactly as version() finds it; only its Version header line is read.
"""

from __future__ import annotations


def package_version(name: str) -> str | None:
    """The installed version of a distribution (the same string as importlib.metadata.version), None when it
    is not installed."""
    from importlib import metadata

    try:
        dist = metadata.distribution(name)
    except metadata.PackageNotFoundError:
        return None
    text = dist.read_text("METADATA") or dist.read_text("PKG-INFO") or ""
    header = text.replace("\r\n", "\n").split("\n\n", 1)[0]
    for line in header.split("\n"):
        key, colon, value = line.partition(":")
        if colon and key.strip().lower() == "version":
            return value.strip()
    return dist.version  # no header line (an unusual file): the full parse
