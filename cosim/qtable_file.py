"""The tabular learner's model file: a Q-table and its visit counts in an .npz (Algorithm 1's trained model).

`experiments.train` writes one per mode and `--prior` starts a run from one (`experiments.models` checks it).
"""

from __future__ import annotations

import zipfile
import zlib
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
    """Read a Q-table and its visit counts written by `save_q_table`; one ValueError naming the file and what is
    wrong for any file that is not one (empty, truncated, not an .npz archive, other arrays or dtypes)."""
    try:
        with open(path, "rb") as file:
            head = file.read(4)
        if not head:
            raise ValueError("empty")
        if head != b"PK\x03\x04":  # every .npz is a zip archive (numpy.lib.format, NEP 1)
            raise ValueError("not an .npz archive (no zip header)")
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in ("q", "visits", "format_version") if name in data.files}
    except (zipfile.BadZipFile, EOFError, zlib.error) as exc:
        raise ValueError(f"{path}: truncated or corrupt .npz ({exc})") from None
    except ValueError as exc:
        raise ValueError(f"{path}: {str(exc).splitlines()[0]}") from None
    return _checked_table(path, arrays)


def _checked_table(path: str | Path, arrays: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The (q, visits) of a Q-table file's arrays, or ValueError naming the file and what is wrong."""
    version = arrays.get("format_version")
    if version is None or version.shape != () or version.dtype.kind not in "iu" or int(version) != TABLE_FORMAT_VERSION:
        raise ValueError(f"{path}: not a Q-table file of format version {TABLE_FORMAT_VERSION}")
    q, visits = arrays.get("q"), arrays.get("visits")
    if q is None or visits is None:
        raise ValueError(f"{path}: no {'q' if q is None else 'visits'} array")
    if q.dtype.kind != "f" or visits.dtype.kind not in "iu":
        raise ValueError(f"{path}: q of dtype {q.dtype} and visits of {visits.dtype}, not floats and integers")
    if q.ndim != 2 or visits.shape != q.shape:
        raise ValueError(f"{path}: q {q.shape} and visits {visits.shape} are not equal (states, actions) arrays")
    if not np.isfinite(q).all() or (visits < 0).any():
        raise ValueError(f"{path}: q has non-finite entries or visits negative counts")
    return q.astype(np.float64), visits.astype(np.int64)


def model_states(path: Path) -> int:
    """The number of states of a Q-table file (OSError or ValueError if it is none)."""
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
    except (OSError, ValueError) as exc:
        raise ConfigError("prior_path", path, f"a readable Q-table .npz ({exc})") from None
    if q.shape != (n_states, n_actions):
        raise ConfigError("prior_path", path, f"a ({n_states}, {n_actions}) Q-table, not {q.shape}")
    return q
