"""The sweep ETA (jaxlander.sweep.eta) on cell costs and durations, never a clock: the scheduler's
run is replayed (first in, first out on W workers, evaluate cells after their sources), and the
ETA the bar would show is compared with the true end, after each cell and at moments between."""

from __future__ import annotations

import csv
import heapq
import json
from pathlib import Path

import numpy as np
import pytest

from jaxlander.sweep.cells import cell_cost, cost_parts
from jaxlander.sweep.eta import Eta, EtaCell, eta_group, format_duration, progress_curve

DATA = Path(__file__).resolve().parents[1] / "data"


def run_order(cells: dict[str, EtaCell]) -> list[str]:
    """schedule.run_order on EtaCells: evaluations of agents already there first, then the
    longest first."""
    return sorted(
        cells, key=lambda h: (cells[h].source is None or cells[h].source in cells, -cells[h].cost)
    )


def simulate(cells: dict[str, EtaCell], took: dict[str, float], workers: int):
    """The scheduler's run, exactly: [(time, "submitted" | "finished", hash)], time-ordered."""
    waiting = run_order(cells)
    events, queue, done, running = [], [], set(), []  # running: heap of (end, hash)

    def submit_and_start(now):
        for h in [h for h in waiting if cells[h].source in done or cells[h].source not in cells]:
            waiting.remove(h)
            queue.append(h)
            events.append((now, "submitted", h))
        while queue and len(running) < workers:
            h = queue.pop(0)
            heapq.heappush(running, (now + took[h], h))

    submit_and_start(0.0)
    while running:
        now, h = heapq.heappop(running)
        done.add(h)
        events.append((now, "finished", h))
        submit_and_start(now)
    return events


def eta_errors(cells, took, workers, *, lo=0.10, hi=0.90, estimate=None, ticks=200, reports=None):
    """|ETA - true time left| / true time left at every check while lo..hi of the work is done
    (the work done: finished cells' seconds plus the running ones' elapsed, over all seconds).
    With `reports` ({hash: fraction of its budget after t seconds}), each running cell reports
    its progress at every check, as the local executor's workers do."""
    events = simulate(cells, took, workers)
    true_end, total = events[-1][0], sum(took.values())
    eta = Eta(cells, run_order(cells), workers)
    estimate = estimate or (lambda eta, now: eta.remaining(now))
    moments = list(np.linspace(0.0, true_end, ticks, endpoint=False)[1:])
    errors, finished = [], 0.0

    def check(now):
        for h, start in eta.running.items():
            if reports and h in reports:
                eta.progressed(h, reports[h](now - start), now - start, now)
        work = (finished + sum(min(now - s, took[h]) for h, s in eta.running.items())) / total
        if eta.took and lo <= work <= hi:
            errors.append(abs(estimate(eta, now) - (true_end - now)) / (true_end - now))

    for now, what, h in events:
        while moments and moments[0] < now:
            check(moments.pop(0))
        if what == "submitted":
            eta.submitted(h, now)
        else:
            eta.finished(h, now, took[h])
            finished += took[h]
            check(now)
    return np.array(errors)


def committed_paper_sweep():
    """The 65 cells of the paper sweep committed in results/ (2 workers, at f6ee5e9): their
    settings' costs under today's cost model, and the seconds each took."""
    cells, took = {}, {}
    with (DATA / "paper-cell-times.csv").open(newline="") as f:
        for row in csv.DictReader(f):
            config = {k: int(row[k]) for k in ("episodes", "total_steps") if row[k]}
            cost = cell_cost(
                row["kind"], row["algorithm"], config, int(row["eval_episodes"]), int(row["seeds"])
            )
            group = eta_group(row["kind"], row["algorithm"], config)
            cells[row["hash"]] = EtaCell(cost, group, row["source"] or None)
            took[row["hash"]] = float(row["wall_time_s"])
    return cells, took


def paper_budget_cells(revision: str | None = None, sweep: str | None = None):
    """Committed cells of the paper's sweeps at the paper's budgets
    (tests/data/paper_budget_cells.py), those computed at `revision` for `sweep` if given: their
    costs under today's cost model, the seconds each took, and for each fixed-budget training cell
    the fraction of its budget it would report after t seconds (from its own returns.csv: its env
    steps so far taken as its training time so far)."""
    cells, took, reports = {}, {}, {}
    with (DATA / "paper-budget-cells.csv").open(newline="") as f:
        for row in csv.DictReader(f):
            if (revision and not row["git_revision"].startswith(revision)) or (
                sweep and row["sweep"] != sweep
            ):
                continue
            config, env = json.loads(row["config"]), json.loads(row["env"])
            args = (
                row["kind"],
                row["algorithm"],
                config,
                int(row["eval_episodes"]),
                int(row["seeds"]),
            )
            train, evaluation = cost_parts(*args, env=env)
            cells[row["hash"]] = EtaCell(
                train + evaluation,
                eta_group(*args[:3]),
                row["source"] or None,
                curve=progress_curve(*args[:3]),
                train_share=train / (train + evaluation),
            )
            took[row["hash"]] = float(row["wall_time_s"])
            if row["step_shares"]:
                shares = [0.0, *map(float, row["step_shares"].split(";"))]
                budget = np.linspace(0.0, 1.0, len(shares))
                train_s = float(row["train_wall_time_s"])
                reports[row["hash"]] = lambda t, s=shares, b=budget, w=train_s: float(
                    np.interp(t / w, s, b)
                )
    return cells, took, reports


def paper_like(rng, spread=0.2):
    """A synthetic sweep shaped like `sweep paper` at the paper's budgets: 16 long Sarsa cells,
    13 DQN cells, the random agent, 36 short evaluations of their agents. Each group converts
    cost to seconds at its own rate (within 30% of each other, as measured), and each cell
    is off its group's rate by a random factor (lognormal, sd `spread`: the committed cells'
    spread is 0.2 to 0.35)."""
    rate = {
        "train sarsa": 65e-6,
        "train dqn": 63e-6,
        "train random": 50e-6,
        "evaluate sarsa": 75e-6,
        "evaluate dqn": 48e-6,
    }
    cells = {
        f"s{i}": EtaCell(cell_cost("train", "sarsa", {"episodes": 10_000}, 100, 3), "train sarsa")
        for i in range(16)
    }
    cells |= {
        f"d{i}": EtaCell(cell_cost("train", "dqn", {"total_steps": 250_000}, 100, 3), "train dqn")
        for i in range(13)
    }
    cells["r"] = EtaCell(cell_cost("train", "random", {"episodes": 10_000}, 100, 3), "train random")
    evaluate = cell_cost("evaluate", "sarsa", {}, 100, 3)
    cells |= {f"es{i}": EtaCell(evaluate, "evaluate sarsa", source=f"s{i % 3}") for i in range(24)}
    cells |= {f"ed{i}": EtaCell(evaluate, "evaluate dqn", source=f"d{i % 2}") for i in range(12)}
    took = {h: c.cost * rate[c.group] * float(rng.lognormal(0.0, spread)) for h, c in cells.items()}
    return cells, took


@pytest.mark.parametrize("workers", [1, 2])
def test_eta_of_the_committed_paper_sweep_is_within_25_percent_after_10_percent_of_the_work(
    workers,
):
    errors = eta_errors(*committed_paper_sweep(), workers)
    assert errors.size > 100
    assert errors.max() <= 0.25, f"worst {errors.max():.2f}"
    assert np.median(errors) <= 0.12


@pytest.mark.parametrize("workers", [1, 2])
def test_eta_of_synthetic_paper_sized_sweeps_is_within_25_percent_after_10_percent_of_the_work(
    workers,
):
    """Over 20 random sweeps: typically within 10%, past 25% at most one check in ten (what
    the cells' own spread allows: the first 10% of the work is two or three cells)."""
    errors = np.concatenate(
        [
            eta_errors(*paper_like(np.random.default_rng(seed)), workers, ticks=60)
            for seed in range(20)
        ]
    )
    assert np.median(errors) <= 0.10
    assert np.quantile(errors, 0.9) <= 0.25, f"90th percentile {np.quantile(errors, 0.9):.2f}"


@pytest.mark.parametrize("workers", [1, 2])
def test_running_cells_reports_keep_the_live_forces_runs_eta_honest(workers):
    """The forces sweep of session 2 at 9886506 (15 cells: 12 evaluations of the clean tables
    under the forces, then the medium, large and regular_11 retrained tables; 7339 s on 1 worker)
    showed +46% once its evaluations were done: the Sarsa tables borrowed the evaluations' rate
    (forced Sarsa evaluations take 1.5-3x a training unit) until the first one ended 45 min
    later. The cost model's force factors are measured on these very cells, so the replay checks
    the estimator, not the model: with the running cells' reports it holds; without, it cannot."""
    cells, took, reports = paper_budget_cells(revision="9886506", sweep="forces")
    assert len(cells) == 15
    blind = eta_errors(cells, took, workers)
    told = eta_errors(cells, took, workers, reports=reports)
    assert np.median(told) <= 0.05, f"median {np.median(told):.2f}"
    assert np.quantile(told, 0.9) <= 0.20 and told.max() <= 0.30, f"worst {told.max():.2f}"
    assert np.median(told) < np.median(blind) and told.max() < blind.max()


def test_a_report_of_a_cell_slower_than_its_cost_says_moves_the_eta_before_it_ends():
    cells = {
        "a": EtaCell(100.0, "train sarsa", curve="linear"),
        "b": EtaCell(100.0, "train sarsa", curve="linear"),
        "e": EtaCell(10.0, "evaluate sarsa"),
    }
    eta = Eta(cells, ["e", "a", "b"], 1)
    for h in ("e", "a", "b"):
        eta.submitted(h, 0.0)
    eta.finished("e", 1.0, 1.0)  # 0.1 s per unit: a and b 10 s each, by the evaluation's rate
    assert eta.remaining(1.0) == pytest.approx(20.0)
    eta.progressed("a", 0.25, 10.0, 11.0)  # a quarter of a in 10 s: a takes 40 s, and so will b
    assert eta.remaining(11.0) == pytest.approx(30.0 + 40.0, rel=0.02)
    eta.progressed("a", 0.01, 0.4, 1.4)  # under TRUST_SHARE: not used
    assert "a" in eta.reports and eta._self_estimate("a", 1.4, 10.0) is None


def test_time_share_follows_the_sarsa_curve_and_a_fixed_budget_is_linear():
    from jaxlander.sweep.eta import SARSA_TIME_AT_EPISODES, time_share

    assert time_share("linear", 0.3) == pytest.approx(0.3)
    assert time_share("sarsa", 0.1) == pytest.approx(SARSA_TIME_AT_EPISODES[1])
    assert time_share("sarsa", 0.125) == pytest.approx(
        (SARSA_TIME_AT_EPISODES[1] + SARSA_TIME_AT_EPISODES[2]) / 2
    )
    assert time_share("sarsa", 0.0) == 0.0 and time_share("sarsa", 1.5) == 1.0


def test_a_cells_per_second_eta_is_not_honest_on_the_same_sweep():
    """What the tests above guard against: tqdm's (elapsed / cells done) x cells left, when the
    long cells run first and the short ones last."""

    def naive(eta, now):
        return now / len(eta.took) * (len(eta.cells) - len(eta.took))

    errors = eta_errors(*committed_paper_sweep(), 2, estimate=naive)
    assert np.median(errors) > 0.5


def test_workers_running_at_once_divide_the_remaining_time():
    cells = {f"c{i}": EtaCell(cost=10.0, group="g") for i in range(9)}
    for workers, left in ((1, 8 * 5.0), (3, 2 * 5.0)):
        eta = Eta(cells, list(cells), workers)
        for h in list(cells)[:workers]:
            eta.submitted(h, 0.0)
        eta.finished("c0", 5.0, 5.0)  # 0.5 s per cost unit: every cell takes 5 s
        # one worker: 8 cells one after another; three: c1, c2 end now, then 6 cells, 3 at once
        assert eta.remaining(5.0) == pytest.approx(left)


def test_a_running_cell_counts_only_its_time_left():
    cells = {h: EtaCell(cost=100.0, group="g") for h in "abc"}
    eta = Eta(cells, list("abc"), 2)
    eta.submitted("a", 0.0)
    eta.submitted("b", 0.0)
    eta.submitted("c", 0.0)  # queued behind them
    eta.finished("a", 8.0, 8.0)  # 0.08 s per unit: b ends at 8, c (starts then) at 16
    assert eta.remaining(8.0) == pytest.approx(8.0)
    assert eta.work_done(8.0) == pytest.approx(16.0 / 24.0)
    eta.finished("b", 8.0, 8.0)
    assert eta.remaining(12.0) == pytest.approx(4.0)  # c's 4 s already behind it


def test_a_running_cell_past_its_expected_time_raises_the_rate():
    cells = {h: EtaCell(cost=100.0, group="g") for h in "abcd"}
    eta = Eta(cells, list("abcd"), 2)
    for h in "abcd":
        eta.submitted(h, 0.0)
    eta.finished("a", 10.0, 10.0)
    assert eta.rate("g", 10.0) == pytest.approx(0.1)
    # at 30 s, b has run 30 s: it takes at least that, so the rate is at least (10 + 30) / 200
    assert eta.rate("g", 30.0) >= 0.2
    assert eta.remaining(30.0) > eta.remaining(10.0) - 20.0


def test_each_group_calibrates_its_own_rate_shrunk_toward_the_overall_one():
    cells = {
        "s1": EtaCell(10.0, "train sarsa"),
        "s2": EtaCell(10.0, "train sarsa"),
        "d1": EtaCell(10.0, "train dqn"),
        "d2": EtaCell(10.0, "train dqn"),
        "e1": EtaCell(10.0, "evaluate dqn", source="d2"),
    }
    eta = Eta(cells, list(cells), 1)
    assert eta.remaining(0.0) is None and eta.work_done(0.0) is None  # nothing calibrated yet
    for h, now, took in (("s1", 10.0, 10.0), ("d1", 40.0, 30.0)):
        eta.submitted(h, now - took)
        eta.finished(h, now, took)
    overall = 40.0 / 20.0
    assert eta.rate("evaluate dqn") == pytest.approx(overall)  # no cell of its own yet
    assert eta.rate("train sarsa") == pytest.approx((10.0 + 10.0 * overall) / 20.0)  # 1.5
    assert eta.rate("train dqn") == pytest.approx((30.0 + 10.0 * overall) / 20.0)  # 2.5
    # one worker: s2 (15 s), d2 (25 s), then its evaluation (20 s)
    assert eta.remaining(40.0) == pytest.approx(60.0)


def test_an_evaluate_cell_waits_for_its_source_on_an_idle_worker():
    cells = {"t": EtaCell(100.0, "g"), "u": EtaCell(10.0, "g"), "e": EtaCell(10.0, "g", source="t")}
    eta = Eta(cells, ["t", "u", "e"], 2)
    eta.submitted("t", 0.0)
    eta.submitted("u", 0.0)
    eta.finished("u", 1.0, 1.0)  # 0.1 s per unit: t ends at 10, then e runs 1 s
    assert eta.remaining(1.0) == pytest.approx(10.0)


def test_format_duration():
    assert [format_duration(s) for s in (None, 12.4, 245, 3720)] == ["?", "12s", "4m05s", "1h02m"]
