"""State discretisation: bin boundaries, no leader, unknown / not-applicable merge gap, bad bins."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cosim.state import StateSpace
from radios.config import ConfigError

SPACE = StateSpace(
    headway_edges_s=(1.0, 2.0, 4.0),
    speed_edges_m_s=(10.0,),
    dv_edges_m_s=(-1.0, 1.0),
    merge_gap_edges_s=(2.0,),
)


def _one(space: StateSpace = SPACE, h: float = 3.0, v: float = 5.0, dv: float = 0.0, gap: float = 1.0,
         known: bool = True, before: bool = True) -> tuple[int, int, int, int]:
    state = space.index(np.array([h]), np.array([v]), np.array([dv]), np.array([gap]),
                        np.array([known]), np.array([before]))
    return tuple(int(b[0]) for b in np.unravel_index(state, space.shape))  # type: ignore[return-value]


def test_shape_and_n_states() -> None:
    # 4 headway, 2 speed, 3 dv bins; merge gap 2 bins + unknown + not applicable.
    assert SPACE.shape == (4, 2, 3, 4)
    assert SPACE.n_states == 96
    assert StateSpace().n_states == 9 * 6 * 8 * 8


@pytest.mark.parametrize(
    ("headway_s", "expected_bin"),
    [(0.0, 0), (1.0, 0), (1.0001, 1), (2.0, 1), (3.9, 2), (4.0, 2), (4.1, 3), (100.0, 3)],
)
def test_headway_bins_are_right_closed(headway_s: float, expected_bin: int) -> None:
    # (e_{i-1}, e_i]: a headway of exactly t_min = 2 s is in the same bin as 1.5 s (both reward 0).
    assert _one(h=headway_s)[0] == expected_bin


def test_no_leader_is_top_headway_bin_and_neutral_dv() -> None:
    assert _one(h=np.inf)[0] == 3
    assert _one(h=np.nan)[0] == 3
    assert _one(dv=np.nan)[2] == 1  # the bin holding 0: no relative motion
    assert _one(dv=-5.0)[2] == 0 and _one(dv=5.0)[2] == 2


def test_merge_gap_bins_unknown_and_not_applicable() -> None:
    assert _one(gap=1.0)[3] == 0
    assert _one(gap=-1.0)[3] == 0  # absolute value
    assert _one(gap=3.0)[3] == 1
    assert _one(gap=np.inf)[3] == 1
    assert _one(gap=1.0, known=False)[3] == SPACE.merge_gap_unknown_bin == 2
    assert _one(gap=np.nan, known=True)[3] == SPACE.merge_gap_unknown_bin
    # Past the merge the gap does not matter, known or not.
    assert _one(gap=1.0, known=True, before=False)[3] == SPACE.merge_gap_not_applicable_bin == 3
    assert _one(gap=1.0, known=False, before=False)[3] == SPACE.merge_gap_not_applicable_bin


def test_index_is_vectorised_and_broadcasts() -> None:
    h = np.array([0.5, 1.5, 3.0, np.inf])
    states = SPACE.index(h, 12.0, 0.0, 5.0, True, False)
    assert states.shape == (4,)
    assert states.dtype == np.int64
    hb, vb, dvb, gb = np.unravel_index(states, SPACE.shape)
    np.testing.assert_array_equal(hb, [0, 1, 2, 3])
    np.testing.assert_array_equal(vb, [1, 1, 1, 1])
    np.testing.assert_array_equal(dvb, [1, 1, 1, 1])
    np.testing.assert_array_equal(gb, [3, 3, 3, 3])


@given(
    st.lists(
        st.tuples(
            st.floats(allow_nan=True, allow_infinity=True),
            st.floats(-50, 50),
            st.floats(allow_nan=True, allow_infinity=True),
            st.floats(allow_nan=True, allow_infinity=True),
            st.booleans(),
            st.booleans(),
        ),
        min_size=1,
        max_size=30,
    )
)
def test_index_always_in_range(rows: list[tuple]) -> None:
    space = StateSpace()
    cols = [np.array(c) for c in zip(*rows, strict=True)]
    states = space.index(*cols)
    assert ((states >= 0) & (states < space.n_states)).all()


def test_distinct_bins_give_distinct_states() -> None:
    grid = np.stack(np.meshgrid(*[np.arange(n) for n in SPACE.shape], indexing="ij"), -1).reshape(-1, 4)
    flat = np.ravel_multi_index(tuple(grid.T), SPACE.shape)
    assert len(np.unique(flat)) == SPACE.n_states


@pytest.mark.parametrize(
    ("field", "edges"),
    [
        ("headway_edges_s", (1.0, 1.0, 2.0)),
        ("speed_edges_m_s", (5.0, 4.0)),
        ("dv_edges_m_s", ()),
        ("merge_gap_edges_s", (1.0, float("nan"))),
        ("merge_gap_edges_s", (1.0, float("inf"))),
        ("headway_edges_s", 3.0),
    ],
)
def test_bad_bins_raise_config_error_naming_the_field(field: str, edges: object) -> None:
    with pytest.raises(ConfigError) as err:
        StateSpace(**{field: edges})  # type: ignore[arg-type]
    assert err.value.field == field
    assert field in str(err.value)


def test_numpy_edges_accepted_and_stored_as_tuple() -> None:
    space = StateSpace(speed_edges_m_s=np.array([5, 10, 15]))  # type: ignore[arg-type]
    assert space.speed_edges_m_s == (5.0, 10.0, 15.0)


def test_nan_speed_rejected() -> None:
    with pytest.raises(ValueError, match="speed"):
        SPACE.index(3.0, np.nan, 0.0, 1.0, True, True)
