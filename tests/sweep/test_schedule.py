"""The sweep's run order and the cell costs it sorts by."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from jaxlander.sweep.cells import cell_cost, dqn_step_units
from jaxlander.sweep.schedule import Job, run_order
from jaxlander.train.dqn_config import preset


def _job(kind: str, cost: float, source: str | None = None) -> Job:
    src = SimpleNamespace(hash=source) if source else None
    return Job(SimpleNamespace(kind=kind, cost=cost, source=src, label=kind))


def test_ready_evaluations_go_first_then_the_longest_cells():
    jobs = {
        "short": _job("train", 10.0),
        "long": _job("train", 100.0),
        "eval-ready": _job("evaluate", 1.0, source="done"),
        "eval-waiting": _job("evaluate", 2.0, source="long"),
    }
    order = run_order(list(jobs), jobs, finished={"done"})
    assert order == ["eval-ready", "long", "short", "eval-waiting"]


def test_fast_preset_keeps_its_calibrated_step_cost_and_the_paper_preset_costs_more():
    fast, paper = preset("fast").to_dict(), preset("paper").to_dict()
    assert (
        abs(dqn_step_units(fast) - 2.7) < 1e-9
    )  # tests/data/paper-cell-times.csv is in these units
    # one update call per env step, its dispatch cost not shared by 8 envs: about 7x the cost
    assert 5 < dqn_step_units(paper) / dqn_step_units(fast) < 10


def test_the_paper_dqn_cell_sorts_before_a_10000_episode_sarsa_cell():
    paper = preset("paper").to_dict()
    sarsa = cell_cost("train", "sarsa", {"episodes": 10_000}, 100, 3)
    dqn = cell_cost("train", "dqn", {**paper, "total_steps": 400_000}, 100, 3)
    assert dqn > 2 * sarsa


def test_a_cell_under_a_random_force_costs_more_than_the_same_cell_clean():
    def sarsa(force):
        return cell_cost("train", "sarsa", {"episodes": 10_000}, 100, 3, env={"force": force})

    clean = sarsa("none")
    assert clean == cell_cost("train", "sarsa", {"episodes": 10_000}, 100, 3)
    assert 2.5 < sarsa("regular_01") / clean < 3.0  # 1686-1764 s against 600-630 s
    # medium and large episodes run longer: 2644 s and 2315 s against the regular forces' 1729
    assert sarsa("medium") / sarsa("regular_01") == pytest.approx(2644 / 1729)
    assert sarsa("regular_01") < sarsa("large") < sarsa("medium")
    # DQN: only the env's share of a step grows
    fast = preset("fast").to_dict()
    assert dqn_step_units(fast) < dqn_step_units(fast, 2.8) < 2.8 * dqn_step_units(fast)


def test_a_sarsa_cell_with_one_env_per_seed_costs_what_it_measured():
    from jaxlander.sweep.cells import sarsa_env_share

    assert sarsa_env_share(16) == 1.0
    assert abs(sarsa_env_share(1) - 7.3) < 0.05  # 4478 s against about 615 s at 16 envs per seed
    one = cell_cost("train", "sarsa", {"episodes": 10_000, "envs_per_seed": 1}, 100, 3)
    sixteen = cell_cost("train", "sarsa", {"episodes": 10_000, "envs_per_seed": 16}, 100, 3)
    assert 6 < one / sixteen < 7.3  # the evaluation's share is the same for both


def test_a_resolved_cell_with_one_env_per_seed_costs_more_than_the_16_env_one():
    """envs_per_seed is a Sarsa trainer option (train_options), not a config field: the cost of
    the resolved cell must still see it, or the 1-env ablation cell is scheduled as a short one."""
    from jaxlander.sweep.cells import resolve_cell

    def cost(envs: int) -> float:
        flat = {"algorithm": "sarsa", "sarsa.episodes": 10_000, "sarsa.envs_per_seed": envs}
        return resolve_cell(flat, (0, 1, 2)).cost

    assert 6 < cost(1) / cost(16) < 7.3
