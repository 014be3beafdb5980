"""Fixtures for the campaign tests."""

from pathlib import Path

import pytest


@pytest.fixture
def write_campaign(tmp_path):
    def write(text: str, name: str = "campaign.toml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return write
