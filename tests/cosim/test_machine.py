import ast
import platform
import re
from importlib import metadata

import numpy as np

from cosim.machine import machine


def test_the_machine_names_the_libraries_that_run():
    m = machine()
    assert m["numpy"] == np.__version__ and m["python"] == platform.python_version()
    assert m["libsumo"] == metadata.version("libsumo") and m["simpy"] == metadata.version("simpy")
    assert m["cpu"].strip() == m["cpu"] != ""


def test_numpy_simd_is_what_numpy_reports_found(capsys):
    np.show_runtime()
    found = ast.literal_eval(re.search(r"'found': (\[[^\]]*\])", capsys.readouterr().out, re.S).group(1))
    assert machine()["numpy_simd"] == (",".join(found) or "baseline")
