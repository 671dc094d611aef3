"""The channel core is plain Python compiled by numba: uncompiled (NUMBA_DISABLE_JIT=1) it gives the same records."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

SCENARIO = """
import json, sys
import numpy as np, simpy
from radios.ieee80211p.config import ChannelConfig, Ieee80211pConfig
from radios.ieee80211p.frames import AccessCategory
from radios.ieee80211p.medium import Medium

env = simpy.Environment()
medium = Medium(env, np.random.SeedSequence(5), Ieee80211pConfig(channel=ChannelConfig(nakagami_m=1.5)))
radios = [medium.add_radio(i, (60.0 * i, 0.0)) for i in range(8)]
offsets = np.random.default_rng(5).integers(0, 3_000_000, size=(4, 8))

def send(radio, at, ac):
    yield env.timeout(at)
    if not radio.removed:
        radio.send(bytes(100 + 20 * ac), AccessCategory(ac))

for k, row in enumerate(offsets):
    for radio, offset in zip(radios, row.tolist()):
        env.process(send(radio, k * 3_000_000 + offset, k))

def leave():
    yield env.timeout(7_000_000)
    medium.remove_radio(3)

env.process(leave())
env.run()
out = {name: column.tolist() for name, column in medium.records.transmissions().items()}
out |= {"rx_" + name: np.nan_to_num(column, nan=-1e9).tolist() for name, column in medium.records.receptions().items()}
out |= {"busy_" + name: np.nan_to_num(column).tolist() for name, column in medium.channel_busy_ratio().items()}
json.dump(out, sys.stdout)
"""


def _run(disable_jit: bool) -> dict[str, list]:
    env = dict(os.environ, NUMBA_DISABLE_JIT="1" if disable_jit else "0")
    done = subprocess.run([sys.executable, "-c", SCENARIO], capture_output=True, text=True, check=True, env=env)
    return json.loads(done.stdout)


def test_the_core_uncompiled_gives_the_same_records_as_compiled() -> None:
    compiled, plain = _run(False), _run(True)
    assert compiled.keys() == plain.keys()
    assert len(compiled["frame_id"]) > 20 and len(compiled["rx_frame_id"]) > 100
    for name in compiled:
        np.testing.assert_array_equal(compiled[name], plain[name], err_msg=name)
