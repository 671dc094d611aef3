"""`python -m experiments.bench`: the list of benchmarks on --help, and bad input to any of them refused with
one line and exit status 2 before it runs."""

from __future__ import annotations

import json

import pytest

from experiments.bench import names
from experiments.bench.__main__ import main
from experiments.cli import run_cli


@pytest.mark.parametrize("flag", ["--help", "-h"])
def test_help_lists_the_benchmarks(capsys: pytest.CaptureFixture[str], flag: str) -> None:
    assert run_cli("experiments.bench", main, [flag]) == 0
    out, err = capsys.readouterr()
    assert err == "" and out.startswith("usage: python -m experiments.bench NAME")
    assert out.splitlines()[-1] == "benchmarks: " + ", ".join(names())


@pytest.mark.parametrize(("argv", "message"), [
    (["nosuch"], "benchmark 'nosuch' is unknown"),
    ([], "benchmark '(none)' is unknown"),
    (["lte_digest", "--check", "{missing}"], "argument --check: cannot read {missing}: No such file or directory"),
    (["lte_digest", "--check", "{garbage}"], "argument --check: {garbage} is not a digest file"),
    (["lte_digest", "--check", "{not_digests}"], "argument --check: {not_digests} is not a digest file"),
    (["lte_digest", "--save", "{tmp}"], "argument --save: cannot write {tmp}: Is a directory"),
    (["lte_digest", "--only", "nosuch"], "unknown scenario 'nosuch'"),
    (["lte", "--seconds", "1e300"], "argument --seconds: '1e300' is not a number >= 1e-06 and <= 86400"),
    (["lte", "--ues", "100000000"], "argument --ues: '100000000' is not an integer >= 1 and <= 10000"),
    (["lte", "--bytes", "1000000000"], "argument --bytes: '1000000000' is not an integer >= 1 and <= 1e+06"),
    (["lte_vehicles", "--sim-time", "1e300"], "argument --sim-time: '1e300' is not a number >= 1e-06"),
    (["lte_vehicles", "--interval-ms", "0"], "argument --interval-ms: '0' is not an integer >= 1"),
    (["radio", "--duration", "1e-12"], "argument --duration: '1e-12' is not a number >= 1e-06 and <= 86400"),
    (["radio", "--repeats", "100000"], "argument --repeats: '100000' is not an integer >= 1 and <= 1000"),
    (["run", "--sim-time", "1e300"], "argument --sim-time: '1e300' is not a number >= 1e-06 and <= 1e+09"),
    (["run", "--mode", "v2v"], "mode='v2v' is invalid"),
    (["run", "--prior", "maybe"], "prior='maybe' is invalid"),
    (["run", "--prior", "trained", "--reward", "paper_max"],
     "argument --prior: no trained model results/models/"
     "v2x_scalars_informed-stopline-lanes-radar_paper_max_1s-shielded_relay-messages.npz: train it with"),
    (["env", "--mode", "v2v"], "mode='v2v' is invalid"),
    (["env", "--repeats", "0"], "argument --repeats: '0' is not an integer >= 1 and <= 1000"),
    (["kernel", "--flow-rate", "1e9"], "argument --flow-rate: '1e9' is not a number >= 0 and <= 10000"),
    (["kernel", "--flow-rate", "-5"], "argument --flow-rate: '-5' is not a number >= 0"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys: pytest.CaptureFixture[str],
                                          argv: list[str], message: str) -> None:
    files = {"missing": tmp_path / "missing.json", "garbage": tmp_path / "garbage.json",
             "not_digests": tmp_path / "list.json", "tmp": tmp_path}
    files["garbage"].write_bytes(b"\xff\xfe not json")
    files["not_digests"].write_text(json.dumps({"digests": [1, 2]}))
    monkeypatch.setenv("COSIM_CACHE", str(tmp_path / "cache"))  # SUMO's files would be made here
    before = sorted(tmp_path.iterdir())
    argv = [arg.format(**files) for arg in argv]
    assert run_cli("experiments.bench", main, argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("experiments.bench: error: ") and message.format(**files) in err
    assert sorted(tmp_path.iterdir()) == before  # nothing written, SUMO not started
