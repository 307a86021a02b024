import imageio.v2 as imageio
import numpy as np
import pytest

from jaxlander.agents.baselines import RandomAgent
from jaxlander.agents.saved import save_agent_object
from jaxlander.analysis.episode_gifs import render_gif
from jaxlander.cli.main import main
from jaxlander.env.heuristic import HeuristicAgent
from jaxlander.train.eval_protocol import evaluate


def test_gif_shows_the_same_episode_the_evaluation_scores(tmp_path):
    out = tmp_path / "h.gif"
    returns = render_gif(HeuristicAgent(), out, episodes=1, seed=2, frame_skip=4)
    frames = imageio.mimread(out)
    assert len(frames) > 10 and frames[0].shape == (200, 300, 3)
    assert np.ptp(frames[0][:20, :150]) > 0  # the text box is drawn
    first = evaluate(HeuristicAgent(), episodes=1, seed=2, num_envs=1)
    assert returns[0] == pytest.approx(first.returns[0], abs=1e-3)


def test_render_cli(tmp_path, capsys):
    agent = save_agent_object(tmp_path / "r.npz", RandomAgent(1))
    assert main(["render", str(agent), "--out", str(tmp_path / "r.gif"), "--frame-skip", "5"]) == 0
    assert (tmp_path / "r.gif").stat().st_size > 1000
    assert "returns" in capsys.readouterr().out
