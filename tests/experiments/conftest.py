"""Fixtures of the experiments' tests: an in-process Dask client for the sweeps' runs."""

from __future__ import annotations

import pytest
from distributed import Client


@pytest.fixture(scope="module")
def client():
    """One in-process worker and thread, no dashboard: the sweep's runs one after the other, in this process."""
    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as c:
        yield c
