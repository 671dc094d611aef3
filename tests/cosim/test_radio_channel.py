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


def test_obu_types_are_bit_sets_of_their_radios() -> None:
    from cosim.obu import Obu
    from cosim.radio_channel import _HAS_80211P, _HAS_LTE

    assert Obu.DUAL == Obu.DSRC | Obu.CELLULAR
    has = {o: (bool(o & _HAS_80211P), bool(o & _HAS_LTE)) for o in Obu}
    assert has == {Obu.DSRC: (True, False), Obu.CELLULAR: (False, True), Obu.DUAL: (True, True)}
