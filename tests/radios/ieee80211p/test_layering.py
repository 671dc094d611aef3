"""The radio imports only numpy, simpy, numba (its channel core), the standard library and its own modules
(DESIGN.md layering)."""

from __future__ import annotations

import json
import subprocess
import sys


def test_importing_the_radio_loads_nothing_else() -> None:
    # numba (the channel core's compiler) is imported first: what it loads itself is its own business
    code = ("import json, sys, numba; before = set(sys.modules); import radios.ieee80211p.medium; "
            "print(json.dumps(sorted(set(sys.modules) - before)))")
    loaded = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                       check=True).stdout)
    allowed = set(sys.stdlib_module_names) | {"numpy", "simpy", "numba", "radios"}
    foreign = {name for name in loaded if name.split(".")[0].lstrip("_") not in allowed
               and name.split(".")[0] not in allowed}
    assert "radios.ieee80211p.medium" in loaded
    assert foreign == set()
