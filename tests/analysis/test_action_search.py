"""The clairvoyant action search: episodes replay exactly from their seed and actions, the
search commits a sequence that replays to the score it reports, and the command's errors."""

import numpy as np
import pytest

from jaxlander.analysis.action_search import (
    Episode,
    SearchConfig,
    _outcome,
    base_episode,
    base_policy,
    main,
    play,
    search_episode,
    summary,
)

FORCE = {"force": "large", "failure": 0.2}


def test_an_episode_replays_exactly_from_its_seed_and_actions():
    actions = np.random.default_rng(0).integers(0, 4, 300).tolist()
    a, b = play(FORCE, 3, actions), play(FORCE, 3, actions)
    assert a == b and a.length <= 300
    assert play(FORCE, 4, actions) != a  # another seed, other draws


def test_the_outcome_reads_gymnasiums_terminal_reward():
    assert _outcome(True, 100.0 - 3.0) == "landed"
    assert _outcome(True, -100.0 + 2.0) == "crashed"
    assert _outcome(False, 0.5) == "time limit"


def test_the_controller_lands_a_clean_episode_and_the_search_keeps_a_landing():
    controller = base_policy(None)
    base = base_episode({}, 0, controller)
    assert base.outcome == "landed" and base.ret > 200
    small = SearchConfig(candidates=4, replan=25, horizon=50)
    found = search_episode({}, 0, small, np.random.default_rng(0), controller)
    assert found.outcome == "landed" and found.ret > 200 and found.length < 1000


def test_summary_counts_outcomes():
    eps = [
        Episode(0, 250.0, 200, "landed"),
        Episode(1, -50.0, 90, "crashed"),
        Episode(2, 120.0, 1000, "time limit"),
    ]
    s = summary(eps)
    assert (s["landed"], s["crashed"], s["time_limit"], s["episodes"]) == (1, 1, 1, 3)
    assert s["share_ge_200"] == pytest.approx(1 / 3) and s["mean"] == pytest.approx(320 / 3)


def test_an_unknown_condition_is_refused_with_the_allowed_ones(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--out", str(tmp_path), "--conditions", "force_huge"])
    assert exit_info.value.code == 2
    assert "distinct names from ['force_large', " in capsys.readouterr().err


def test_the_command_writes_episodes_summary_and_provenance(tmp_path):
    assert (
        main(
            [
                "--out",
                str(tmp_path),
                "--conditions",
                "clean",
                "--episodes",
                "2",
                "--candidates",
                "3",
                "--horizon",
                "20",
            ]
        )
        == 0
    )
    lines = (tmp_path / "summary.csv").read_text().splitlines()
    assert lines[0].startswith("condition,method,mean,ci_low,ci_high,episodes")
    assert [ln.split(",")[:2] for ln in lines[1:]] == [
        ["clean", "controller"],
        ["clean", "search over the controller"],
    ]
    assert len((tmp_path / "episodes.csv").read_text().splitlines()) == 5
    assert (tmp_path / "provenance.json").exists()


def test_a_saved_agent_can_be_the_base_and_a_bad_file_is_one_line(tmp_path, capsys):
    import jax

    from jaxlander.agents.dqn_agent import DQNAgent
    from jaxlander.agents.qnetwork import QNetwork, init_params
    from jaxlander.agents.saved import save_agent_object

    params = init_params(QNetwork(hidden=(8,)), jax.random.key(0))
    path = save_agent_object(tmp_path / "tiny.npz", DQNAgent(params, (8,)))
    agent = base_policy(path)
    episode = base_episode({"force": "large"}, 0, agent)
    again = base_episode({"force": "large"}, 0, base_policy(path))
    assert episode == again and episode.length >= 1
    assert main(["--out", str(tmp_path / "o"), "--base", str(tmp_path / "missing.npz")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --base: ") and "missing.npz" in err and err.count("\n") == 1
