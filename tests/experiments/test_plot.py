"""The figures are drawn from the tidy CSVs alone: summary statistics, the files, and bad tables refused."""

from __future__ import annotations

import pandas as pd
import pytest

from experiments import plot
from experiments.cli import run_cli
from experiments.study import STUDY


def _table(sweep: str) -> pd.DataFrame:
    """A sweep's table of runs made with the study's settings (`experiments.study`)."""
    rows = []
    for mode, fedavgs in (("none", ("none",)), ("v2x", ("scalars", "qtable"))):
        for fedavg in fedavgs:
            for x in (1000.0, 1400.0):
                for seed, accidents in enumerate((10, 14)):
                    rows.append({"sweep": sweep, "mode": mode, "fedavg": fedavg, "x": x, "seed_index": seed,
                                 "status": "ok", "accidents": accidents + x / 100, "cumulative_reward": 5.0,
                                 **plot.VARIANT_DEFAULTS})
    rows.append({**rows[0], "seed_index": 2, "status": "failed", "accidents": 1e9})
    return pd.DataFrame(rows)


def test_summary_is_the_mean_and_student_t_interval_of_finished_runs():
    s = plot.summary(_table("flow_rate"), "accidents")
    point = s[(s["mode"] == "none") & (s["x"] == 1000.0)].iloc[0]
    assert point["n"] == 2  # the failed run is left out
    assert point["mean"] == pytest.approx(22.0)
    assert point["ci95"] == pytest.approx(12.706 * 8 ** 0.5 / 2 ** 0.5)  # t(1 dof) * sd / sqrt(n), sd = sqrt(8)


def test_plot_redraws_every_csv_it_finds(tmp_path):
    _table("flow_rate").to_csv(tmp_path / "flow_rate.csv", index=False)
    _table("reward").to_csv(tmp_path / "reward.csv", index=False)
    assert plot.main(["flow_rate", "reward", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fig5_flow_rate.png").stat().st_size > 10_000
    assert (tmp_path / "reward.png").stat().st_size > 10_000
    assert plot.main(["sim_time", "--out", str(tmp_path)]) == 1  # no CSV: nothing drawn


HEADER = "sweep,mode,fedavg,x,seed_index,status,accidents,cumulative_reward\n"
BAD_CSVS = {
    "empty": b"",
    "header only": HEADER.encode(),
    "not UTF-8": HEADER.encode() + b"reward,none,none,1400,0,ok,\xff\xfe,1.0\n",
    "non-numeric metric": (HEADER + "reward,none,none,1400,0,ok,3,lots\n").encode(),
    "non-numeric x": (HEADER + "reward,none,none,far,0,ok,3,1.0\n").encode(),
    "not a sweep table": b"a,b\n1,2\n",
    "ragged": (HEADER + 'reward,none,none,1400,0,ok,3,1.0,"x\n').encode(),
    "unknown mode": (HEADER + "reward,v2v,none,1400,0,ok,3,1.0\n").encode(),
}


@pytest.mark.parametrize("case", [*BAD_CSVS, "figure path is a folder"])
def test_a_bad_table_or_figure_path_is_one_line_exit_2_and_nothing_drawn(tmp_path, capsys, case):
    _table("flow_rate").to_csv(tmp_path / "flow_rate.csv", index=False)  # a good one, drawn first if at all
    if case in BAD_CSVS:
        (tmp_path / "reward.csv").write_bytes(BAD_CSVS[case])
    else:
        _table("reward").to_csv(tmp_path / "reward.csv", index=False)
        (tmp_path / "reward.png").mkdir()
    before = sorted(p.name for p in tmp_path.iterdir())
    status = run_cli("experiments.plot", plot.main, ["flow_rate", "reward", "--out", str(tmp_path)])
    out, err = capsys.readouterr()
    assert status == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("experiments.plot: error: ") and "Traceback" not in err
    assert "reward" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no figure, not even the good one's


@pytest.mark.parametrize("option", [["--relay-to-server", "copies"], ["--decision", "2s-made"]])
def test_a_variant_the_table_has_no_runs_of_is_one_line_exit_2(tmp_path, capsys, option):
    _table("reward").to_csv(tmp_path / "reward.csv", index=False)
    status = run_cli("experiments.plot", plot.main, ["reward", "--out", str(tmp_path), *option])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "has no runs of" in err and option[1] in err
    assert not (tmp_path / "reward.png").exists()


def test_the_safety_figure_needs_two_safety_layers_in_the_reward_table(tmp_path):
    one = _table("reward").assign(x=1400.0)
    one.to_csv(tmp_path / "reward.csv", index=False)
    assert plot.main(["reward", "--out", str(tmp_path)]) == 0
    assert not (tmp_path / "safety.png").exists()  # records of one layer only: no comparison to draw
    both = pd.concat([one.assign(safety="off", accidents=one["accidents"] + 50), one])
    both.to_csv(tmp_path / "reward.csv", index=False)
    assert plot.main(["reward", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "safety.png").stat().st_size > 10_000
    drawn = plot.plot_safety(both, tmp_path, {"safety": "informed", "reward": "flow_merge", "prior": "none",
                                              "outages": "none"})
    assert drawn is None  # no run of that reward: nothing to compare


def test_the_safety_figure_takes_the_papers_federation_when_a_radio_mode_also_ran_without_it(tmp_path):
    """A reward table that also holds V2X without federation (`--fedavg none`) draws V2X's scalars runs."""
    one = _table("reward").assign(x=1400.0)
    alone = one[one["mode"] == "v2x"].assign(fedavg="none", accidents=1e6)
    table = pd.concat([one.assign(safety="off"), one.assign(safety="informed-stopline-lanes"),
                       alone.assign(safety="off")])
    runs = plot.safety_runs(table, {"reward": "flow_merge", "prior": "trained", "outages": "none"})
    assert set(zip(runs["mode"], runs["fedavg"], strict=True)) == {("none", "none"), ("v2x", "scalars")}
    assert plot.plot_safety(table, tmp_path, plot.default_variant(table)) == tmp_path / "safety.png"


def test_the_safety_figure_of_borrowed_models_takes_the_lenders_own_runs():
    """Under `--prior trained-informed` the off and sumo runs drive the informed layer's model; the informed
    runs that drive it are its own `trained` ones."""
    one = _table("reward").assign(x=1400.0, reward="flow_merge")
    table = pd.concat([one.assign(safety="off", prior="trained-informed"), one.assign(safety="sumo", prior="none"),
                       one.assign(safety="informed", prior="trained")])
    variant = {"reward": "flow_merge", "prior": "trained-informed", "outages": "none", "t_u_s": 0.1}
    runs = plot.safety_runs(table, variant)
    assert sorted(set(runs["safety"])) == ["informed", "off"] and set(runs["fedavg"]) == {"none", "scalars"}
    assert len(runs) == 2 * len(one[one["fedavg"] != "qtable"])
    assert set(plot.safety_runs(table, {**variant, "prior": "trained"})["safety"]) == {"informed"}


def test_the_safety_figure_of_the_studys_layer_is_safety_png_and_another_layers_has_its_own_name(tmp_path):
    """Learners trained behind the study's layer (informed-stopline-lanes-radar, 1 s decisions), driven behind off
    and sumo too: the figure orders the layers off, sumo, then the labelled informed one, as `safety.png`; the
    learners of another layer and timing get a name that says so."""
    lender = STUDY.layer.label
    one = _table("reward").assign(x=1400.0)
    table = pd.concat([one.assign(safety="informed", prior="trained", decision="t_u"),  # another variant's
                       one.assign(safety=lender, prior="trained"), one.assign(safety="sumo", prior=f"trained-{lender}"),
                       one.assign(safety="off", prior=f"trained-{lender}")])
    variant = {"reward": "flow_merge", "prior": f"trained-{lender}", "outages": "none", "t_u_s": 0.1,
               "decision": STUDY.decision_label, "relay_to_server": "messages"}
    assert sorted(set(plot.safety_runs(table, variant)["safety"])) == [lender, "off", "sumo"]
    drawn = plot.plot_safety(table, tmp_path, variant)
    assert drawn == tmp_path / "safety.png" and drawn.stat().st_size > 10_000
    other = {"reward": "flow_merge", "prior": "trained-informed", "outages": "none", "t_u_s": 0.1, "decision": "t_u",
             "relay_to_server": "frame"}
    assert plot.safety_path(tmp_path, other) == tmp_path / "safety-informed-t_u-relay-frame.png"


def test_the_safety_figure_compares_layers_not_one_layers_precedences(tmp_path):
    """The reward table holds the study's layer (`--precedence radar`) and the same layer under `--precedence
    rule`, each from its own model (`trained`): the default sweep draws no safety figure (one layer), rather than
    the two precedences over `safety.png`; the off/sumo runs of the study's learners still draw it with the
    study's informed runs."""
    lender, rule = STUDY.layer.label, "informed-stopline-lanes"
    assert lender == f"{rule}-radar"
    one = _table("reward").assign(x=1400.0, decision=STUDY.decision_label, relay_to_server="messages")
    table = pd.concat([one.assign(safety=lender, prior="trained"),
                       one.assign(safety=rule, prior="trained"),
                       one.assign(safety="off", prior=f"trained-{lender}"),
                       one.assign(safety="sumo", prior=f"trained-{lender}")])
    variant = {"reward": "flow_merge", "prior": "trained", "outages": "none", "t_u_s": 0.1,
               "decision": STUDY.decision_label, "relay_to_server": "messages"}
    assert plot.plot_safety(table, tmp_path, {**variant, "safety": lender}) is None
    assert plot.plot_safety(table, tmp_path, {**variant, "safety": rule}) is None
    assert not (tmp_path / "safety.png").exists()
    assert plot.one_label_per_layer({lender, rule, "off"}, rule) == {rule, "off"}
    assert plot.one_label_per_layer({lender, rule, "off"}, "off") == {lender, "off"}
    drawn = plot.plot_safety(table, tmp_path, {**variant, "safety": "off", "prior": f"trained-{lender}"})
    assert drawn == tmp_path / "safety.png" and drawn.stat().st_size > 10_000


def test_a_relay_server_variant_is_drawn_alone_named_and_said(tmp_path):
    table = _table("reward").assign(x=1400.0).drop(columns="relay_to_server")  # made before the option: frames
    split = table.assign(relay_to_server="messages", cumulative_reward=table["cumulative_reward"] + 1)
    both = pd.concat([table, split])
    variant = plot.default_variant(both)  # the study's: messages
    assert set(plot.of_variant(both, variant)["relay_to_server"]) == {"messages"}
    assert plot.plot_sweep(plot.SWEEPS["reward"], both, tmp_path, variant) == tmp_path / "reward.png"
    frames = {**variant, "relay_to_server": "frame"}
    assert plot.plot_sweep(plot.SWEEPS["reward"], both, tmp_path, frames) == tmp_path / "reward-relay-frame.png"
    assert "relay to server messages" in plot.variant_label(variant)
    assert "relay to server frame" in plot.variant_label(frames)
    assert plot.default_variant(table)["relay_to_server"] == "frame"  # a table from before it has frames


def test_the_freshness_horizon_shown_is_the_studys_at_the_update_interval_asked_for(tmp_path):
    paper = _table("reward").assign(x=1400.0).drop(columns="freshness_s")  # made before the option: 1 s
    fixed = paper.assign(t_u_s=1.0, cumulative_reward=paper["cumulative_reward"] + 1)  # t_u 1 s, still 1 s
    scaled = fixed.assign(freshness_s=10.0, cumulative_reward=paper["cumulative_reward"] + 2)  # the study's there
    both = pd.concat([paper, fixed, scaled])
    assert plot.default_variant(both)["freshness_s"] == 1.0  # at the paper's t_u the study's is 1 s
    slow = plot.default_variant(both, {"t_u_s": 1.0})
    assert slow["freshness_s"] == 10.0 and set(plot.of_variant(both, slow)["cumulative_reward"]) == {7.0}
    assert plot.plot_sweep(plot.SWEEPS["reward"], both, tmp_path, slow) == tmp_path / "reward-tu1.png"
    stale = plot.default_variant(both, {"t_u_s": 1.0, "freshness_s": 1.0})
    assert plot.plot_sweep(plot.SWEEPS["reward"], both, tmp_path, stale) == tmp_path / "reward-tu1-fresh1s.png"
    assert "freshness 10 s" in plot.variant_label(slow) and "freshness" not in plot.variant_label(stale)
    (tmp_path / "reward-tu1.png").unlink()
    both.to_csv(tmp_path / "reward.csv", index=False)  # the command line's --t-u alone asks for the study's horizon
    assert plot.main(["reward", "--out", str(tmp_path), "--t-u", "1"]) == 0 and (tmp_path / "reward-tu1.png").exists()


def test_an_accidents_figure_draws_the_papers_points_and_zooms_on_the_series_near_zero():
    table = _table("flow_rate")
    low = table[table["mode"] == "v2x"].assign(accidents=0.5)  # the fleets that hear: near zero
    table = pd.concat([table[table["mode"] == "none"], low])
    fig = plot.draw_sweep(plot.SWEEPS["flow_rate"], table, "study")
    every, zoomed = fig.axes
    paper = {line.get_label(): line for line in every.get_lines() if line.get_label().startswith("paper")}
    assert sorted(paper) == ["paper: V2I FL", "paper: V2X FL", "paper: no FL"]
    assert list(paper["paper: no FL"].get_ydata()) == [0, 1, 6]  # 1000, 1200, 1800 veh/h, as the text gives them
    assert [round(x, -1) for x in paper["paper: V2I FL"].get_xdata()] == [1000, 1200, 1800]
    assert zoomed.get_ylim()[1] < 5 < every.get_ylim()[1]  # the paper's V2I 4 at 1800 veh/h still shows zoomed
    zoomed_labels = {c.get_label() for c in zoomed.containers}
    assert not any("no FL (no" in label for label in zoomed_labels) and len(zoomed_labels) == 2  # v2x's two
    assert fig.texts[0].get_text() == "Fig. 5: accidents vs merge flow rate (study)"
    assert fig.legends and not every.get_legend()  # one legend, outside the axes


def test_the_reward_figure_sets_the_papers_rewards_beside_ours_on_their_own_axis():
    fig = plot.draw_sweep(plot.SWEEPS["reward"], _table("reward").assign(x=1400.0), "study")
    ours, paper = fig.axes
    assert [round(bar.get_height()) for bar in paper.patches] == [1360, 2142, 2518]
    assert [t.get_text() for t in paper.get_xticklabels()] == ["no FL", "V2I FL", "V2X FL"]
    assert all(bar.get_height() == 5.0 for bar in ours.patches)


def test_a_figure_title_says_study_for_the_studys_runs_and_what_differs_otherwise():
    study = plot.VARIANT_DEFAULTS
    assert plot.preset_label(study, True) == "study"
    slow = {**study, "t_u_s": 1.0, "freshness_s": 10.0}
    assert plot.preset_label(slow, False) == "t_u 1 s, freshness 10 s"
    stale = {**study, "t_u_s": 1.0, "freshness_s": 1.0}  # the horizon is said though it is the records' old one
    assert plot.preset_label(stale, False) == "t_u 1 s, freshness 1 s"
    assert plot.preset_label({**study, "safety": "off", "prior": "trained-x"}, False, ("safety", "prior")) == "study"
