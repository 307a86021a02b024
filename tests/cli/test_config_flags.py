"""The settings flags of `train dqn` and `train sarsa` are their config classes' fields: every
field is a documented flag in --help, each flag parses into its field (a preset's values given as
flags rebuild it), a new field is a new flag with no other edit, and the presets and the
trainer's defaults are read from their sources, not copied."""

import argparse
import dataclasses
import inspect
from dataclasses import dataclass, field

import pytest

from jaxlander.agents.sarsa_config import SarsaConfig
from jaxlander.cli import config_flags, run_args, train_dqn, train_sarsa
from jaxlander.cli.errors import UsageError
from jaxlander.cli.main import build_parser, main
from jaxlander.train.dqn_config import DEFAULT_PRESET, PRESETS, DQNConfig

CONFIGS = {"dqn": DQNConfig, "sarsa": SarsaConfig}


def subparser(parser, name):
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices[name]


def train_parser(algorithm: str):
    return subparser(subparser(build_parser(), "train"), algorithm)


def help_text(algorithm: str, capsys) -> str:
    with pytest.raises(SystemExit) as exc:
        main(["train", algorithm, "--help"])
    assert exc.value.code == 0
    return capsys.readouterr().out


def as_flags(cls, config) -> list[str]:
    """`config`'s every field as the flags that give it, typed as a user would."""
    argv = []
    for f in config_flags.settings_fields(cls):
        value, flag = getattr(config, f.name), config_flags.flag(f)
        if isinstance(value, bool):
            argv.append(flag if value else "--no-" + flag.removeprefix("--"))
        else:
            argv += [flag, config_flags.shown(value)]
    return argv


def parsed(argv, tmp_path):
    """The arguments of `train ...` with the settings filled as a run fills them."""
    args = build_parser().parse_args([*argv, "--out", str(tmp_path / "run")])
    run_args.fill_settings(args, args.algorithm)
    return args


@pytest.mark.parametrize("algorithm", CONFIGS)
def test_every_field_is_a_documented_flag(algorithm, capsys):
    cls = CONFIGS[algorithm]
    text = help_text(algorithm, capsys)
    actions = {a.dest: a for a in train_parser(algorithm)._actions}
    for f in dataclasses.fields(cls):
        assert config_flags.flag(f) in text, f.name
        action = actions[config_flags.dest(f)]
        assert config_flags.flag(f) in action.option_strings
        assert action.help.startswith(f.metadata["help"]), f.name
        assert "(default" in action.help, f.name


def test_every_dqn_preset_given_as_flags_over_another_rebuilds_it(tmp_path):
    for name, config in PRESETS.items():
        other = next(n for n in PRESETS if PRESETS[n] != config)
        args = parsed(["train", "dqn", "--preset", other, *as_flags(DQNConfig, config)], tmp_path)
        assert train_dqn.build_config(args) == config, name


def test_dqn_flags_left_out_keep_the_presets_values(tmp_path):
    assert train_dqn.build_config(parsed(["train", "dqn"], tmp_path)) == PRESETS[DEFAULT_PRESET]
    for name, config in PRESETS.items():
        args = parsed(["train", "dqn", "--preset", name, "--lr", "0.002"], tmp_path)
        assert train_dqn.build_config(args) == dataclasses.replace(config, lr=0.002)
    # a combination the preset's own values would refuse, given whole, is accepted
    args = parsed(["train", "dqn", "--epsilon-start", "0.03", "--epsilon-end", "0.01"], tmp_path)
    assert train_dqn.build_config(args).epsilon_start == 0.03


def test_sarsa_flags_parse_into_the_config(tmp_path):
    assert train_sarsa.build_config(parsed(["train", "sarsa"], tmp_path)) == SarsaConfig()
    config = SarsaConfig(
        episodes=7, alpha=0.5, gamma=0.9, epsilon_schedule="code", scheme="3x3y", extra={"a": 1}
    )
    args = parsed(["train", "sarsa", *as_flags(SarsaConfig, config)], tmp_path)
    assert train_sarsa.build_config(args) == config


def test_the_presets_and_the_trainers_defaults_are_read_not_copied(tmp_path):
    from jaxlander.train.sarsa_trainer import train_sarsa as trainer

    preset = train_parser("dqn")._option_string_actions["--preset"]
    assert preset.choices == tuple(PRESETS)
    assert all(f"'{name}'" in preset.help for name in PRESETS)
    envs = inspect.signature(trainer).parameters["envs_per_seed"].default
    assert parsed(["train", "sarsa"], tmp_path).envs_per_seed == envs


def test_a_value_the_config_refuses_names_its_flag(tmp_path):
    with pytest.raises(UsageError, match=r"^argument --batch-size: batch_size must be"):
        train_dqn.build_config(parsed(["train", "dqn", "--batch-size", "0"], tmp_path))
    with pytest.raises(UsageError, match="epsilon_end <= epsilon_start"):  # only both together
        train_dqn.build_config(
            parsed(["train", "dqn", "--epsilon-start", "0.5", "--epsilon-end", "0.9"], tmp_path)
        )


@dataclass(frozen=True, kw_only=True)
class DQNConfigLater(DQNConfig):
    """DQNConfig with a field added later: one declaration, nothing else edited."""

    warmup: int = field(default=3, metadata={"help": "an option added later"})


@dataclass(frozen=True, kw_only=True)
class SarsaConfigLater(SarsaConfig):
    trace_decay: float = field(default=0.0, metadata={"help": "an option added later"})


def test_a_new_field_is_a_new_flag_with_no_other_edit(monkeypatch, capsys, tmp_path):
    presets = {n: DQNConfigLater(**dataclasses.asdict(p)) for n, p in PRESETS.items()}
    monkeypatch.setattr(train_dqn, "DQNConfig", DQNConfigLater)
    monkeypatch.setattr(train_dqn, "PRESETS", presets)
    monkeypatch.setattr(train_sarsa, "SarsaConfig", SarsaConfigLater)
    for algorithm in CONFIGS:
        assert "an option added later (default" in help_text(algorithm, capsys)

    args = parsed(["train", "dqn", "--warmup", "5"], tmp_path)
    assert args.warmup == 5 and args._settings_defaults["warmup"] is None  # the preset's
    assert config_flags.given(args, DQNConfigLater)["warmup"] == 5
    assert config_flags.build(presets["paper"], args, DQNConfigLater) == dataclasses.replace(
        presets["paper"], warmup=5
    )
    args = parsed(["train", "sarsa", "--trace-decay", "0.5"], tmp_path)
    assert train_sarsa.build_config(args) == SarsaConfigLater(trace_decay=0.5)
    assert parsed(["train", "sarsa"], tmp_path).trace_decay == 0.0  # its default


def test_a_field_the_flags_cannot_parse_must_say_how():
    @dataclass(frozen=True, kw_only=True)
    class Odd:
        sizes: tuple[int, ...] = field(default=(1,), metadata={"help": "sizes"})

    with pytest.raises(TypeError, match="Odd.sizes"):
        config_flags.add_config_flags(argparse.ArgumentParser(), Odd)

    @dataclass(frozen=True, kw_only=True)
    class Undocumented:
        n: int = 1

    with pytest.raises(TypeError, match="help"):
        config_flags.add_config_flags(argparse.ArgumentParser(), Undocumented)


class _Crash(Exception):
    """A run that dies at a check point, as a kill would."""


def _without_setting(path, name: str) -> None:
    """Checkpoint PATH as a run made before setting NAME existed would have written it."""
    import json

    import numpy as np

    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(arrays["__meta__"].tobytes())
    del header["meta"]["cli"][name]
    arrays["__meta__"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    with open(path, "wb") as f:
        np.savez_compressed(f, **arrays)


@pytest.mark.slow
def test_a_run_started_before_a_setting_existed_still_resumes(tmp_path, monkeypatch):
    """run.json and the checkpoints record the settings flags; one started before a field had a
    flag recorded nothing for it (and ran with its default): resuming it continues that run."""
    import json

    from jaxlander.train.resume import RunDir

    out = tmp_path / "run"
    calls = {"n": 0}

    def due(self, total):
        calls["n"] += 1
        if calls["n"] == 3:
            raise _Crash
        return True

    argv = ["train", "sarsa", "--scheme", "3x3y", "--episodes", "40", "--seeds", "0,1"]
    argv += ["--envs-per-seed", "2", "--eval-episodes", "1", "--no-progress"]
    with monkeypatch.context() as mp:
        mp.setattr(RunDir, "due", due)
        with pytest.raises(_Crash):
            main([*argv, "--out", str(out)])
    run = json.loads((out / "run.json").read_text())
    assert run["cli"]["extra"] == {}
    del run["cli"]["extra"]
    (out / "run.json").write_text(json.dumps(run))
    for checkpoint in out.glob("checkpoint*.npz"):
        _without_setting(checkpoint, "extra")
    assert main(["train", "sarsa", "--resume", str(out), "--no-progress"]) == 0
    assert (out / "evaluation.json").is_file() and not list(out.glob("checkpoint*"))
