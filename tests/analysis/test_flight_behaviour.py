"""flight_behaviour: how episodes end, action shares and where the lander spends its end."""

import numpy as np
import pytest

from jaxlander.analysis.flight_behaviour import episode_stats, main, play, summary_row


def test_an_episode_records_its_end_its_action_shares_and_where_it_ended():
    obs = np.zeros((4, 8), dtype=np.float32)
    obs[:, 0] = [0.5, 0.4, -0.2, 0.2]  # x: the second half averages |x| 0.2
    obs[:, 1] = [1.0, 0.5, 0.1, 0.3]
    obs[2:, 6:] = 1.0  # both legs down for the last two steps
    s = episode_stats([2, 2, 0, 1], obs, last_reward=100.0, truncated=False)
    assert s["end"] == "landed"
    assert (s["share_main"], s["share_noop"], s["share_left"], s["share_right"]) == (
        0.5,
        0.25,
        0.25,
        0.0,
    )
    assert s["share_both_legs"] == 0.5
    assert s["abs_x_late"] == pytest.approx(0.2) and s["height_late"] == pytest.approx(0.2)
    assert episode_stats([0], obs[:1], -100.0, False)["end"] == "crashed"
    assert episode_stats([0], obs[:1], -0.5, True)["end"] == "time_limit"


def test_played_episodes_follow_the_evaluation_protocol_and_repeat_under_a_seed():
    from jaxlander.env.heuristic import HeuristicAgent

    played = play(HeuristicAgent(), {}, episodes=3, seed=0, num_envs=2)
    assert len(played) == 3
    again = play(HeuristicAgent(), {}, episodes=3, seed=0, num_envs=2)
    assert [p["return"] for p in played] == [p["return"] for p in again]
    row = summary_row("controller", "clean", 0, played)
    assert row["episodes"] == 3
    assert row["share_landed"] + row["share_crashed"] + row["share_time_limit"] == 1.0
    assert row["mean"] == pytest.approx(np.mean([p["return"] for p in played]))
    # the controller lands in the clean env: its episodes end on the +100, before the limit
    assert row["share_landed"] > 0 and row["mean_length"] < 1000


def test_a_bad_condition_names_the_allowed_ones(tmp_path, capsys):
    assert main(["--out", str(tmp_path), "--conditions", "force_huge"]) == 2
    err = capsys.readouterr().err
    assert "force_huge" in err and "force_large" in err
