"""The radio channel's batching arithmetic against a plain loop."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.channels import frame_pairs


@given(st.lists(st.tuples(st.integers(0, 5), st.integers(1, 4)), min_size=1, max_size=8))
@settings(max_examples=100, deadline=None)
def test_frame_pairs_is_every_receiver_with_every_record_of_its_frame(frames):
    fanout = np.array([f for f, _ in frames])
    sizes = np.array([s for _, s in frames])
    expected = []
    r0 = k0 = 0
    for f, s in frames:
        expected += [(r0 + r, k0 + k) for r in range(f) for k in range(s)]
        r0, k0 = r0 + f, k0 + s
    receiver, record = frame_pairs(fanout, sizes)
    assert list(zip(receiver.tolist(), record.tolist(), strict=True)) == expected


def test_obu_types_carry_table_i_technologies_and_the_channel_serves_the_registered_ones() -> None:
    from cosim.obu import OBU_TECHNOLOGIES, Obu
    from cosim.technologies import TECHNOLOGIES

    assert OBU_TECHNOLOGIES == {Obu.DSRC: ("80211p",), Obu.CELLULAR: ("lte",), Obu.DUAL: ("80211p", "lte")}
    assert list(TECHNOLOGIES) == ["80211p", "lte"]  # the order of sends, deliveries and metrics
    assert {t for techs in OBU_TECHNOLOGIES.values() for t in techs} <= set(TECHNOLOGIES)
