"""The tabular learner's model file: a Q-table and its visit counts in an .npz (Algorithm 1's trained model).

`experiments.train` writes one per mode and `--prior` starts a run from one (`experiments.models` checks it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from radios.config import ConfigError

TABLE_FORMAT_VERSION = 1


def save_q_table(path: str | Path, q: np.ndarray, visits: np.ndarray) -> None:
    """Write a Q-table and its visit counts to an .npz file."""
    q = np.asarray(q, dtype=np.float64)
    visits = np.asarray(visits, dtype=np.int64)
    if q.ndim != 2 or visits.shape != q.shape:
        raise ValueError("save_q_table: q and visits must be equal (n_states, n_actions) arrays")
    np.savez(path, q=q, visits=visits, format_version=np.int64(TABLE_FORMAT_VERSION))


def load_q_table(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a Q-table and its visit counts written by `save_q_table`."""
    with np.load(path, allow_pickle=False) as data:
        if "format_version" not in data or int(data["format_version"]) != TABLE_FORMAT_VERSION:
            raise ValueError(f"{path}: not a Q-table file of format version {TABLE_FORMAT_VERSION}")
        return data["q"].astype(np.float64), data["visits"].astype(np.int64)


def model_states(path: Path) -> int:
    """The number of states of a Q-table file (OSError, ValueError or KeyError if it is none)."""
    return load_q_table(path)[0].shape[0]


def visit_weighted(*tables: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The visit-weighted average of (q, visits) tables and their summed visits; an entry nobody
    visited keeps the first table's value."""
    visits = sum(v for _, v in tables)
    weighted = sum(v * q for q, v in tables)
    return np.where(visits > 0, weighted / np.maximum(visits, 1), tables[0][0]), visits


def accumulate_models(earlier: Path, episode: Path) -> None:
    """Overwrite the `episode` Q-table file with its visit-weighted average with `earlier` (the sample average
    of Sutton and Barto, 2nd ed., 2.4, over the episodes of a training)."""
    save_q_table(episode, *visit_weighted(load_q_table(earlier), load_q_table(episode)))


def load_prior(path: str, n_states: int, n_actions: int) -> np.ndarray:
    """The Q-table of the file at `path`, checked to be (n_states, n_actions); ConfigError (``prior_path``) if not."""
    try:
        q, _ = load_q_table(path)
    except (OSError, ValueError, KeyError) as exc:
        raise ConfigError("prior_path", path, f"a readable Q-table .npz ({exc})") from None
    if q.shape != (n_states, n_actions):
        raise ConfigError("prior_path", path, f"a ({n_states}, {n_actions}) Q-table, not {q.shape}")
    return q
