"""Run records on disk: JSON written atomically (`experiments.atomic`), with provenance and a checksum."""

from __future__ import annotations

import hashlib
import json
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

from experiments.atomic import atomic_file, write_text_atomic

REPO_ROOT = Path(__file__).resolve().parent.parent
#: The field holding a record's checksum: "sha256:" and the digest of the rest of the record.
CHECKSUM = "checksum"


def git_revision() -> str:
    """The checkout's commit (with "-dirty" if its code is modified), or "unknown" outside git.

    Changes under `results/` do not count: a sweep re-run over committed records rewrites them."""
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO_ROOT, capture_output=True, text=True,
                             check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ".",
                                ":(exclude)results"], cwd=REPO_ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return rev + ("-dirty" if dirty else "")


def package_version() -> str:
    try:
        return metadata.version("cosim-v2x")
    except metadata.PackageNotFoundError:
        return "unknown"


def provenance() -> dict[str, str]:
    """Package version and git revision, stored with every record."""
    return {"package_version": package_version(), "git_revision": git_revision()}


def content_checksum(record: dict[str, Any]) -> str:
    """The checksum of everything in `record` but its checksum: the SHA-256 of its canonical JSON (sorted
    keys, no spaces), which a JSON round trip does not change."""
    content = {name: value for name, value in record.items() if name != CHECKSUM}
    text = json.dumps(content, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return "sha256:" + hashlib.sha256(text.encode()).hexdigest()


def checksum_problem(record: dict[str, Any]) -> str | None:
    """Why `record`'s checksum does not vouch for it (None: it matches, or the record has none, as the
    records written before checksums existed)."""
    if CHECKSUM not in record:
        return None
    if record[CHECKSUM] != content_checksum(record):
        return "its checksum does not match its content"
    return None


def write_record(path: Path, record: dict[str, Any]) -> None:
    """Write a run record atomically, with the checksum of its content."""
    write_text_atomic(path, record_json(record))


def record_json(record: dict[str, Any]) -> str:
    """The text of a record file: `record` with the checksum of its content, indented JSON."""
    return json.dumps({**record, CHECKSUM: content_checksum(record)}, indent=1, sort_keys=True, allow_nan=True) + "\n"


def write_json_atomic(path: Path, record: dict[str, Any]) -> None:
    """Write `record` to `path` so that readers see the old file or the whole new one, never a part
    (`experiments.atomic`)."""
    with atomic_file(path) as f:
        json.dump(record, f, indent=1, sort_keys=True, allow_nan=True)
        f.write("\n")
