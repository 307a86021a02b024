"""A tiny `train dqn` run through the CLI, shared by the tests of its network flags."""

import json

from jaxlander.agents.saved import load_agent
from jaxlander.cli.main import main


def train_tiny_dqn(out, *flags: str):
    """(config.json's config, the saved seed-0 agent) of a 200-step, 16-unit run with `flags`."""
    args = ["train", "dqn", "--hidden", "16", "--total-steps", "200", "--envs-per-seed", "2"]
    args += ["--eval-episodes", "2", "--no-progress", *flags, "--out", str(out)]
    assert main(args) == 0
    config = json.loads((out / "config.json").read_text())["config"]
    return config, load_agent(out / "agents/dqn-16-16-seed0.npz")
