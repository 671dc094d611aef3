"""Fixtures for kernel tests: one scenario cache per test session (real SUMO, real netconvert)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def scenario_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("scenario-cache")
