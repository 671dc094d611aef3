"""The command-line plumbing: a signal ends a command with one line and its shell exit status; a closed
output pipe ends it silently."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

# A command whose main sends itself a signal and would then wait for a minute; after run_cli returns, it
# prints whether the SIGTERM handler in place before it was put back.
_CHILD = textwrap.dedent("""
    import os, signal, sys, time
    from experiments.cli import run_cli

    def main(argv):
        os.kill(os.getpid(), getattr(signal, sys.argv[1]))
        time.sleep(60)
        return 0

    status = run_cli("prog", main, [])
    print(signal.getsignal(signal.SIGTERM) is signal.SIG_DFL)
    sys.exit(status)
""")


@pytest.mark.parametrize(("name", "status", "line"), [("SIGTERM", 143, "prog: terminated"),
                                                      ("SIGINT", 130, "prog: interrupted")])
def test_a_signal_ends_the_command_with_one_line_and_its_status(name, status, line):
    done = subprocess.run([sys.executable, "-c", _CHILD, name], capture_output=True, text=True, timeout=50,
                          env={**os.environ, "PYTHONPATH": str(REPO)}, check=False)
    assert done.returncode == status, done.stderr
    assert done.stderr.strip() == line
    assert done.stdout.strip() == "True"  # the default SIGTERM action is back after the command


_WRITER = textwrap.dedent("""
    import sys, time
    from experiments.cli import run_cli

    def main(argv):
        time.sleep(0.5)  # the reader has left by now
        for _ in range(1000):
            print("a line of a table that nobody reads any more")
        return 0

    sys.exit(run_cli("prog", main, []))
""")


def test_a_reader_that_leaves_ends_the_command_silently_with_status_141():
    proc = subprocess.Popen([sys.executable, "-c", _WRITER], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env={**os.environ, "PYTHONPATH": str(REPO)})
    proc.stdout.close()  # as `| head -1` does once it has its line
    stderr = proc.stderr.read().decode()
    assert proc.wait(timeout=50) == 141 and stderr == ""
