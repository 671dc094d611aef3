"""The one RunConfig builder: options left out keep the mode's preset; outages only where radios are."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from cosim.appconfig import mode_preset
from cosim.safety import SafetyConfig
from experiments.configs import (
    add_decision_options,
    add_layer_options,
    add_relay_option,
    build_config,
    decision_from_args,
    layer_from_args,
)
from experiments.models import DEFAULT_T_U_S, model_name, model_path, train_command
from experiments.study import STUDY
from radios.config import ConfigError


def test_options_left_out_keep_the_mode_preset():
    comm, app = mode_preset("v2n")
    cfg = build_config("v2n", safety=app.safety)
    assert cfg.comm == comm and cfg.app == app
    assert (cfg.traffic.flow_rate_veh_h, cfg.kernel.sim_time_s, cfg.seed) == (1400.0, 300.0, 0)


def test_options_given_reach_their_fields():
    cfg = build_config("v2x", flow_rate_veh_h=1000.0, sim_time_s=60.0, seed=5, fedavg="qtable",
                       safety=SafetyConfig(mode="off"), t_u_s=1.0, penetration=0.5, initial_q=2.0, comm_kind="oracle")
    assert (cfg.traffic.flow_rate_veh_h, cfg.kernel.sim_time_s, cfg.seed) == (1000.0, 60.0, 5)
    assert (cfg.app.fedavg, cfg.app.safety.mode, cfg.app.t_u_s, cfg.app.penetration) == ("qtable", "off", 1.0, 0.5)
    assert cfg.app.qlearning.initial_q == 2.0 and cfg.comm.kind == "oracle"


def test_outages_go_to_the_radios_and_are_left_out_without_them():
    outages = {"bs_outages_s": ((10.0, 20.0),), "server_outages_s": ((30.0, 40.0),)}
    radio = build_config("v2x", **outages)
    assert radio.comm.lte.base_station_outages_s == ((10.0, 20.0),)
    assert radio.comm.relay_server.outages_s == ((30.0, 40.0),)
    assert build_config("none", **outages).comm == build_config("none").comm


def test_a_trained_prior_is_the_model_of_this_mode_and_application():
    cfg = build_config("v2x", prior="trained", t_u_s=1.0)
    assert cfg.app.qlearning.prior_path == str(model_path("v2x", cfg.app))
    assert build_config("v2x", prior=Path("/m.npz")).app.qlearning.prior_path == "/m.npz"
    assert build_config("v2x", prior="none").app.qlearning.prior_path is None


def test_a_bad_value_is_named():
    with pytest.raises(ConfigError, match="mode"):
        build_config("v3x")


def test_the_command_lines_default_to_the_studys_settings_and_name_algorithm_1s_timing_t_u():
    p = argparse.ArgumentParser()
    add_layer_options(p)
    add_decision_options(p)
    add_relay_option(p)
    args = p.parse_args([])
    assert layer_from_args(args, mode="informed") == STUDY.layer and STUDY.layer.label == \
        "informed-stopline-lanes-radar"
    assert (args.decision, args.credit, args.relay_to_server) == (1.0, "shielded", "messages")
    app = build_config("v2x", safety=STUDY.layer, **decision_from_args(args, DEFAULT_T_U_S)).app
    assert app.decision_label == "1s-shielded"
    assert p.parse_args(["--decision", "t_u"]).decision is None  # a decision every t_u, Algorithm 1 as printed
    # the yield point and the junction are informed's choices: another layer keeps its plain label
    assert layer_from_args(args, mode="off").label == "off" and layer_from_args(args, mode="sumo").label == "sumo"
    assert layer_from_args(p.parse_args(["--yield-at", "at_once", "--junction", "point", "--precedence", "rule"]),
                           mode="informed").label == "informed"
    with pytest.raises(ConfigError, match="yield_at"):  # a bad choice is refused whatever the layer
        layer_from_args(p.parse_args(["--yield-at", "never"]), mode="off")
    rule = layer_from_args(p.parse_args(["--precedence", "rule"]), mode="informed")
    assert rule.label == "informed-stopline-lanes" and SafetyConfig.from_label(rule.label) == rule
    assert SafetyConfig.from_label(STUDY.layer.label) == STUDY.layer
    assert layer_from_args(p.parse_args(["--precedence", "rule"]), mode="sumo").label == "sumo"
    # a run behind it asks for its own model, by the command that trains it
    app = build_config("v2x", safety=rule, **decision_from_args(args, DEFAULT_T_U_S)).app
    command = train_command("v2x", app, "messages")
    assert " --precedence rule " in command and "--yield-at" not in command


def test_the_freshness_horizon_is_seconds_or_update_intervals_and_names_what_differs_from_1s():
    p = argparse.ArgumentParser()
    add_decision_options(p)
    study = p.parse_args([])  # the study's: 10 update intervals, AppConfig's 1 s at the paper's t_u
    assert decision_from_args(study, DEFAULT_T_U_S)["freshness_s"] == 1.0
    assert decision_from_args(study, 1.0)["freshness_s"] == 10.0
    every_t_u = p.parse_args(["--decision", "t_u"])  # (0.3 s does not divide the study's 1 s decisions)
    assert decision_from_args(every_t_u, 0.3)["freshness_s"] == 3.0  # to the nanosecond, not 3.0000000000000004
    fixed = p.parse_args(["--freshness", "1"])
    assert decision_from_args(fixed, 1.0)["freshness_s"] == 1.0
    for bad in ("0", "-1t_u", "t_u", "soon", "inf"):
        with pytest.raises(SystemExit):
            p.parse_args([f"--freshness={bad}"])  # (= for a plain argparse parser; experiments.cli's takes -1t_u)
    # a model trained at t_u = 1 s with the study's 10 s says so in its name; its command needs no --freshness
    ten = build_config("v2x", safety=STUDY.layer, t_u_s=1.0, **decision_from_args(study, 1.0)).app
    assert ten.freshness_s == 10.0
    assert model_name("v2x", ten).endswith("_tu1_fresh10s_1s-shielded")
    assert "--freshness" not in train_command("v2x", ten)
    one = build_config("v2x", safety=STUDY.layer, t_u_s=1.0, **decision_from_args(fixed, 1.0)).app
    assert model_name("v2x", one).endswith("_tu1_1s-shielded")  # 1 s, AppConfig's: the name of before
    assert " --freshness 1 " in train_command("v2x", one) + " "
    paper = build_config("v2x", safety=STUDY.layer, **decision_from_args(study, DEFAULT_T_U_S)).app
    assert "fresh" not in model_name("v2x", paper)  # 1 s at t_u 0.1 s: the models trained before it was an option
