"""An honest ETA for a sweep: the remaining wall time from each cell's expected cost.

Cells differ in cost by orders of magnitude (a 10,000-episode Sarsa table against a 100-episode
evaluation), and the scheduler starts the longest first, so cells per second says little.
Instead, `CellSpec.cost` (a rough relative cost, in units meant to take about the same time in
every kind of cell) is calibrated into seconds by the cells that have finished: per group (kind,
algorithm and training budget), shrunk toward the rate over all finished cells while a group
has few of its own, and pulled up by running cells already past their expected time. The cells
still to run are then laid out on the workers the way the scheduler runs them (first come,
first served in the order submitted; an evaluate cell only once its source has finished; a
running cell has its elapsed time behind it), and the ETA is when the last one ends.

How close that gets depends on how much the cells of a group vary (tests/sweep/test_eta.py replays
committed sweeps' cell times, and synthetic sweeps with that spread): once 10% of the work is
done the error is typically under 10% and rarely past 25%. A sweep of a few long cells
(sarsa-full: 4) cannot be predicted that well from its first one, unless they report (below).

A running cell can also say how far it is (`progressed`: the share of its training budget
behind it, which the local executor's workers report). That share becomes a share of the cell's
time through the cell's progress curve (a Sarsa table's episodes lengthen as it learns, so its
first tenth of the episodes is about 5% of its time; a fixed budget of DQN env steps is linear),
and the cell then predicts itself: its elapsed time over that share. That prediction joins the
finished cells in the group's rate, so a group is calibrated before its first cell ends.

Times are arguments (`now`), never read from a clock here, so the estimator is tested on
synthetic costs and durations.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

from jaxlander.sweep.cost_model import cost_figures

# The share of a 10,000-episode Sarsa cell's training time behind it after each twentieth of its
# episodes: its env steps so far over all of them (a Sarsa episode's cost is its steps), the
# mean over the 17 committed paper-budget Sarsa cells (sd at most 0.03), measured from their
# returns.csv into sweeps/cost_model.json (cost_model.py).
SARSA_TIME_AT_EPISODES = cost_figures().sarsa_time_at_episodes
CURVES = {"linear": None, "sarsa": SARSA_TIME_AT_EPISODES}
# A running cell predicts its own end once this share of its time is behind it: the Sarsa curve's
# spread there (sd 0.005 at 1.9%) is already smaller than the 1.5-3x between cost-unit rates of
# kinds of cell, which is what a group without a finished cell of its own falls back on.
TRUST_SHARE = 0.02
# ... but its first few percent still vary from cell to cell (a forced cell's early episodes run
# longer than the curve's), so until this share its own pace is blended with its group's rate.
BLEND_SHARE = 0.20


def time_share(curve: str, fraction: float) -> float:
    """The share of a cell's training time behind it when `fraction` of its budget is."""
    f = min(max(float(fraction), 0.0), 1.0)
    points = CURVES[curve]
    if points is None:
        return f
    xs = [i / len(points) for i in range(len(points) + 1)]
    ys = [0.0, *points]
    for x0, x1, y0, y1 in zip(xs, xs[1:], ys, ys[1:]):
        if f <= x1:
            return y0 + (y1 - y0) * (f - x0) / (x1 - x0)
    return 1.0


@dataclass(frozen=True)
class EtaCell:
    cost: float  # CellSpec.cost: relative, not seconds
    group: str  # cells whose cost converts to seconds at one rate (eta_group)
    source: str | None = None  # the cell that must finish before this one is submitted
    curve: str | None = (
        None  # how its reported progress maps to time (CURVES); None: it reports none
    )
    train_share: float = (
        1.0  # the share of its cost that is training (the rest: the final evaluation)
    )


def eta_group(kind: str, algorithm: str, config: dict) -> str:
    """Cells whose cost units take about the same time: one kind, algorithm and training budget
    (a Sarsa table trained longer hovers longer per episode, so its units take longer)."""
    if kind != "train":
        return f"{kind} {algorithm}"
    budget = config.get("total_steps") if algorithm == "dqn" else config.get("episodes")
    return f"{kind} {algorithm} {budget}"


def progress_curve(kind: str, algorithm: str, config: dict) -> str | None:
    """How a cell's reported progress maps to time: a fixed budget only (a DQN that stops on a
    solve cannot say how far it is)."""
    if kind != "train":
        return None
    if algorithm == "sarsa":
        return "sarsa"
    if algorithm == "dqn" and config.get("stop_on_solve", True):
        return None
    return "linear"


def eta_cells(jobs: dict) -> dict[str, EtaCell]:
    """EtaCells of the scheduler's jobs (hash -> Job)."""
    out = {}
    for h, job in jobs.items():
        cell = job.cell
        config = cell.settings["config"]
        evaluation = cell.eval_cost if cell.kind == "train" else 0.0
        out[h] = EtaCell(
            cost=float(cell.cost),
            group=eta_group(cell.kind, cell.algorithm, config),
            source=cell.source.hash if cell.source is not None else None,
            curve=progress_curve(cell.kind, cell.algorithm, config),
            train_share=1.0 - evaluation / cell.cost if cell.cost > 0 else 1.0,
        )
    return out


class Eta:
    """Tracks the cells of one run on `workers` workers and estimates when the last ends."""

    def __init__(self, cells: dict[str, EtaCell], order, workers: int):
        self.cells = cells
        self.workers = max(1, int(workers))
        self.pending = list(order)  # not submitted yet, in the order they will be
        self.queued: list[str] = []  # submitted, waiting for a free worker (first in, first out)
        self.running: dict[str, float] = {}  # hash -> start time
        self.took: dict[str, float] = {}  # finished: hash -> seconds
        self.reports: dict[
            str, tuple[float, float, float]
        ] = {}  # running: hash -> (time share, elapsed, at)
        groups: dict[str, list[float]] = {}
        for cell in cells.values():
            groups.setdefault(cell.group, []).append(cell.cost)
        self.mean_cost = {g: sum(v) / len(v) for g, v in groups.items()}

    # --- events ---------------------------------------------------------------------------

    def submitted(self, h: str, now: float) -> None:
        if h in self.pending:
            self.pending.remove(h)
        if len(self.running) < self.workers:
            self.running[h] = now
        else:
            self.queued.append(h)

    def finished(self, h: str, now: float, seconds: float | None = None) -> None:
        """Cell h ended at `now`; `seconds` is its measured run time (default: since it started)."""
        start = self.running.pop(h, None)
        if start is None and h in self.queued:  # an executor that does not keep submission order
            self.queued.remove(h)
        if seconds is None:
            seconds = now - start if start is not None else 0.0
        self.took[h] = max(float(seconds), 0.0)
        self.reports.pop(h, None)
        while self.queued and len(self.running) < self.workers:
            self.running[self.queued.pop(0)] = now

    def progressed(self, h: str, fraction: float, elapsed: float, now: float) -> None:
        """Running cell h says `fraction` of its training budget is behind it after `elapsed`
        seconds of its own (as of `now`). Ignored for a cell without a progress curve."""
        cell = self.cells.get(h)
        if cell is None or cell.curve is None or h not in self.running:
            return
        share = cell.train_share * time_share(cell.curve, fraction)
        self.reports[h] = (share, max(float(elapsed), 0.0), float(now))

    def _self_estimate(self, h: str, now: float, expected: float) -> float | None:
        """Seconds left of running cell h by its own report, once it has TRUST_SHARE behind it:
        its pace so far, blended with `expected` (its group's rate times its cost) until
        BLEND_SHARE."""
        report = self.reports.get(h)
        if report is None or report[0] < TRUST_SHARE:
            return None
        share, elapsed, at = report
        weight = min(share / BLEND_SHARE, 1.0)
        total = weight * elapsed / share + (1.0 - weight) * max(expected, elapsed)
        return max(total - elapsed - (now - at), 0.0)

    # --- estimates ------------------------------------------------------------------------

    def _rate(self, group: str, samples: list[tuple[EtaCell, float]]) -> float | None:
        """Seconds per cost unit of `group` from (cell, seconds) samples: the group's own ratio,
        shrunk toward the ratio over all samples by one pseudo-cell of the group's mean cost
        (a group's first cell or two say little on their own; cost units are meant to take
        about the same time in every group, so the other groups' cells inform it too)."""
        cost = sum(cell.cost for cell, _ in samples)
        if cost <= 0:
            return None
        overall = sum(seconds for _, seconds in samples) / cost
        mine = [(cell.cost, seconds) for cell, seconds in samples if cell.group == group]
        prior = self.mean_cost.get(group, 0.0)
        if not mine and prior == 0:
            return overall
        own_seconds = sum(seconds for _, seconds in mine)
        own_cost = sum(cost for cost, _ in mine)
        return (own_seconds + prior * overall) / (own_cost + prior)

    def rate(self, group: str, now: float | None = None) -> float | None:
        """Seconds per cost unit for `group`, from the finished cells and the running cells'
        reports (each as the whole cell at its pace so far); None before either. Given `now`,
        a running cell already past its expected time counts as if it ended now: a lower bound
        on its time, which pulls up a rate the finished cells put too low."""
        samples = [(self.cells[h], s) for h, s in self.took.items()]
        samples += [
            (self.cells[h], elapsed / share)  # as if it finished at its pace so far
            for h, (share, elapsed, _) in self.reports.items()
            if share >= TRUST_SHARE
        ]
        rate = self._rate(group, samples)
        if rate is None or now is None:
            return rate
        overdue = [
            (self.cells[h], now - start)
            for h, start in self.running.items()
            if h not in self.reports
            and now - start > self._rate(self.cells[h].group, samples) * self.cells[h].cost
        ]
        return self._rate(group, samples + overdue) if overdue else rate

    def _expected(self, now: float) -> dict[str, float] | None:
        """Expected seconds of every cell at the rates known at `now`."""
        rates = {g: self.rate(g, now) for g in {cell.group for cell in self.cells.values()}}
        if any(r is None for r in rates.values()):
            return None
        return {h: rates[cell.group] * cell.cost for h, cell in self.cells.items()}

    def remaining(self, now: float) -> float | None:
        """Seconds until the last cell ends; None until a cell has finished (nothing calibrated)."""
        expected = self._expected(now)
        if expected is None:
            return None
        end = {}  # simulated end of each unfinished cell, in seconds from now
        for h, start in self.running.items():
            own = self._self_estimate(h, now, expected[h])
            end[h] = own if own is not None else max(start + expected[h] - now, 0.0)
        free = sorted(end.values()) + [0.0] * max(self.workers - len(self.running), 0)
        heapq.heapify(free)  # when each worker is next free
        waiting = self.queued + self.pending  # the queued ones first: submitted, ready now
        submitted = set(self.queued)

        def ready_at(h):
            src = self.cells[h].source
            if h in submitted or src is None or src in self.took or src not in self.cells:
                return 0.0
            return end.get(src)  # None: its source is not laid out yet

        last = max(end.values(), default=0.0)
        while waiting:
            t = heapq.heappop(free)
            known = [(r, i) for i, h in enumerate(waiting) if (r := ready_at(h)) is not None]
            if not known:
                break  # waiting on a cell this run does not have: cannot happen for a valid plan
            ready_now = [k for k in known if k[0] <= t]
            r, i = min(ready_now) if ready_now else min(known)  # first submitted, first run
            h = waiting.pop(i)
            end[h] = max(t, r) + expected[h]
            last = max(last, end[h])
            heapq.heappush(free, end[h])
        return last

    def work_done(self, now: float) -> float | None:
        """The share of the run's expected work (in seconds) that is behind it, 0..1."""
        expected = self._expected(now)
        if expected is None:
            return None
        done = sum(self.took.values())
        left = sum(expected[h] for h in self.queued + self.pending)
        for h, start in self.running.items():
            own = self._self_estimate(h, now, expected[h])
            done += now - start if own is not None else min(now - start, expected[h])
            left += own if own is not None else max(expected[h] - (now - start), 0.0)
        return done / (done + left) if done + left > 0 else 1.0


def format_duration(seconds: float | None) -> str:
    """1h02m, 4m05s, 12s; '?' when unknown."""
    if seconds is None:
        return "?"
    s = int(round(seconds))
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    if s >= 60:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s}s"
