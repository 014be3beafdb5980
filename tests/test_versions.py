"""taxitest.versions reads the same version strings as importlib.metadata.version, for every package a run
records or keys a cache on, and None for one that is not installed."""

from importlib import metadata

import pytest

from taxitest import provenance
from taxitest.airport import positions
from taxitest.routing import route_cache
from taxitest.versions import package_version


@pytest.mark.parametrize("name", sorted({*provenance.PACKAGES, *route_cache.PACKAGES, *positions.PACKAGES,
                                         "taxitest", "pytest", "hypothesis"}))
def test_the_version_is_importlib_metadatas(name):
    try:
        expected = metadata.version(name)
    except metadata.PackageNotFoundError:
        expected = None
    assert package_version(name) == expected


def test_a_package_that_is_not_installed_has_no_version():
    assert package_version("surely-no-such-package-here") is None
