"""bench dqn --engines: the generalist's settings come from sweep robust's file, and the child
processes are told their engine."""

from jaxlander.bench.dqn_engines import ENGINES, generalist_settings


def test_the_generalist_settings_are_sweep_robusts_train_cell():
    config, env = generalist_settings()
    assert config.total_steps == 2_000_000 and config.hidden == (128, 128)
    assert not config.stop_on_solve and len(env["mixture"]) == 5


def test_the_engines_are_the_two_device_settings():
    from jaxlander.train.xla_threads import DEVICE_SETTINGS

    assert sorted(ENGINES.values()) == sorted(DEVICE_SETTINGS)
