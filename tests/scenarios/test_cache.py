"""The scenario cache is keyed and checked by a digest of what built it: a tampered or truncated cached network
is built again, never used; a whole one is reused as it is."""

from __future__ import annotations

import json

import pytest

from scenarios.merge import MANIFEST, MergeConfig, build_digest, build_merge, cached_whole


def _content(net: bytes) -> list[bytes]:
    """A network file without netconvert's "generated on <date>" header line."""
    return [line for line in net.splitlines() if b"generated on" not in line]


@pytest.fixture
def built(tmp_path):
    files = build_merge(MergeConfig(), tmp_path)
    return files, files.net_file.read_bytes(), files.route_file.read_bytes()


def test_a_whole_cached_folder_is_reused_untouched(tmp_path, built):
    files, _, _ = built
    inode = files.net_file.stat().st_ino
    assert cached_whole(files.net_file.parent, build_digest(MergeConfig()))
    assert build_merge(MergeConfig(), tmp_path) == files and files.net_file.stat().st_ino == inode


@pytest.mark.parametrize("damage", ["truncate net", "edit routes", "empty manifest", "no manifest",
                                    "other build"])
def test_a_tampered_or_truncated_cache_is_rebuilt_not_used(tmp_path, built, damage):
    files, net, routes = built
    folder = files.net_file.parent
    if damage == "truncate net":
        files.net_file.write_bytes(net[: len(net) // 3])
    elif damage == "edit routes":
        files.route_file.write_bytes(routes.replace(b'maxSpeed="', b'maxSpeed="9'))
    elif damage == "empty manifest":
        (folder / MANIFEST).write_text("")
    elif damage == "no manifest":
        (folder / MANIFEST).unlink()
    else:
        manifest = json.loads((folder / MANIFEST).read_text())
        (folder / MANIFEST).write_text(json.dumps({**manifest, "key": "0" * 64}))
    assert not cached_whole(folder, build_digest(MergeConfig()))
    again = build_merge(MergeConfig(), tmp_path)
    assert again == files and _content(again.net_file.read_bytes()) == _content(net)
    assert again.route_file.read_bytes() == routes
    assert cached_whole(folder, build_digest(MergeConfig()))
    assert sorted(p.name for p in tmp_path.iterdir()) == [folder.name]  # no broken copy or scratch left


def test_the_build_digest_follows_what_builds_the_files():
    assert build_digest(MergeConfig()) == build_digest(MergeConfig())
    assert build_digest(MergeConfig(flow_rate_veh_h=1000)) != build_digest(MergeConfig())
