"""OBU shares of the Table I scenarios: given shares are checked, and scaled when written to a few digits."""

from __future__ import annotations

import pytest

from cosim.obu import obu_shares
from radios.config import ConfigError


def test_shares_that_sum_to_1_are_kept_as_given():
    assert obu_shares("mixed", (0.5, 0.25, 0.25)) == (0.5, 0.25, 0.25)
    assert obu_shares("mixed", (0.1, 0.2, 0.7)) == (0.1, 0.2, 0.7)  # sums to 1 to 1e-16 only: not rescaled


def test_shares_to_a_few_digits_are_scaled_to_sum_to_1():
    shares = obu_shares("mixed", (0.3333, 0.3333, 0.3333))
    assert shares == pytest.approx((1 / 3, 1 / 3, 1 / 3), abs=1e-15)


@pytest.mark.parametrize("shares", [(0.3, 0.3, 0.3), (-0.5, 1.0, 0.5), (0.5, 0.5), (True, False, False),
                                    (0.5, 0.5, float("nan"))])
def test_bad_shares_are_refused_naming_the_field(shares):
    with pytest.raises(ConfigError, match="shares="):
        obu_shares("mixed", shares)
