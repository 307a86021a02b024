"""bench dqn --engines: the generalist's settings are sweep robust's train cell, and the child
processes are told their engine."""

from jaxlander.bench.dqn_engines import ENGINES, GENERALIST


def test_the_generalist_settings_are_sweep_robusts_train_cell():
    found: dict = {}
    exec(GENERALIST, found)  # what the child process runs first
    config, env = found["config"], found["env"]
    assert config.total_steps == 2_000_000 and config.hidden == (128, 128)
    assert not config.stop_on_solve and len(env.mixture.to_list()) == 5


def test_the_engines_are_the_two_device_settings():
    from jaxlander.train.xla_threads import DEVICE_SETTINGS

    assert sorted(ENGINES.values()) == sorted(DEVICE_SETTINGS)
