"""bench dqn --engines: the generalist's settings are sweep robust's train cell, the child
processes are told their engine, the learner's FLOPs are counted, and a call is timed while
lean steps in another process."""

import time

from jaxlander.bench.dqn_engines import ENGINES, GENERALIST


def test_the_generalist_settings_are_sweep_robusts_train_cell():
    found: dict = {}
    exec(GENERALIST, found)  # what the child process runs first
    config, env = found["config"], found["env"]
    assert config.total_steps == 2_000_000 and config.hidden == (128, 128)
    assert not config.stop_on_solve and len(env.mixture.to_list()) == 5


def test_the_engines_are_the_engine_settings_the_one_device_engine_first():
    from jaxlander.train import learner_engines

    assert sorted(ENGINES) == sorted(learner_engines.ENGINES) and ENGINES[0] == "one-device"


def test_a_gradient_step_is_counted_as_five_forward_passes():
    from jaxlander.bench.dqn_solve import grad_step_flops
    from jaxlander.train.dqn_config import preset

    fast = preset("fast")  # 8 -> 128 -> 128 -> 4, minibatch 128
    assert grad_step_flops(fast) == 5 * 2 * (8 * 128 + 128 * 128 + 128 * 4) * 128
    wide = preset("fast", hidden=(256, 256))
    assert grad_step_flops(wide) == 5 * 2 * (8 * 256 + 256 * 256 + 256 * 4) * 128


def test_the_gradient_work_to_a_solve_counts_the_updates_before_the_solving_parameters():
    from jaxlander.bench.dqn_solve import grad_step_flops, gradient_gflop_to_solve
    from jaxlander.train.dqn_config import preset

    fast = preset("fast")  # 16 env steps an update, 4 gradient steps each, from 5,000 steps
    per_update = 4 * grad_step_flops(fast) / 1e9
    assert gradient_gflop_to_solve(fast, 5_000 + 16 * 10_000) == round(10_000 * per_update)
    assert gradient_gflop_to_solve(fast, 5_000 + 16 * 10_000 + 15) == round(10_000 * per_update)
    assert gradient_gflop_to_solve(fast, 4_000) == 0  # before learning started


def test_a_call_timed_beside_lean_counts_its_calls():
    from jaxlander.bench.dqn_engines import timed_beside_lean

    calls = []
    us = timed_beside_lean(lambda: calls.append(time.sleep(0.01)), seconds=0.3, lead=3.0)
    assert 10_000 <= us < 30_000 and 10 <= len(calls) <= 30


def test_the_generalist_engines_flag_takes_engine_names_and_names_the_allowed_ones(capsys):
    import pytest

    from jaxlander.bench.dqn_solve import build_parser

    args = build_parser().parse_args(["--engines", "--generalist-engines", "process,one-device"])
    assert args.generalist_engines == ("process", "one-device")
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--generalist-engines", "process,fast"])
    assert (
        "--generalist-engines must be distinct names from ['one-device', 'two-devices', "
        "'process'], got 'process,fast'" in capsys.readouterr().err
    )
