"""Tiny shared fixtures (SimPy's `env` idea): an integer-nanosecond environment."""

from __future__ import annotations

import pytest
import simpy


@pytest.fixture
def env() -> simpy.Environment:
    """A fresh SimPy environment; all times are integer nanoseconds."""
    return simpy.Environment(initial_time=0)
