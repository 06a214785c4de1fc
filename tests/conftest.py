"""Shared fixtures: an isolated FMU cache per test session, paths of the shipped missions."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session", autouse=True)
def _isolated_fmu_cache(tmp_path_factory: pytest.TempPathFactory):
    """Build FMUs once per test session into a private cache (never the user's ~/.cache)."""
    if "AUVFORM_CACHE_DIR" not in os.environ:
        os.environ["AUVFORM_CACHE_DIR"] = str(tmp_path_factory.mktemp("fmu-cache"))
    yield


@pytest.fixture(scope="session")
def missions_dir() -> Path:
    return ROOT / "mission"
