"""The trainers' progress bar: Sarsa's over the population's episodes; DQN's over env steps per
seed, each greedy evaluation as it happens, and why training stopped. tqdm is imported only
when the bar is on; everything goes to stderr.

The DQN loop checks its budget and its evaluations every few vector steps, so a seed can step a
little past `total_steps`; the bar counts each seed's steps up to its stop (its solve, or the
budget) and never past the total. When training stops the bar ends there, without an ETA,
saying why: every seed solved, the budget reached, or which seeds did which. Evaluations after
the stop (of the final parameters of seeds that did not solve) print plain lines below the
finished bar.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np


def format_score(record: dict) -> str:
    """'221.5 [205.8, 237.2] (95% CI, 100 episodes)' from an evaluation record."""
    lo, hi = record.get("ci_low"), record.get("ci_high")
    ci = (
        "no CI"
        if lo is None or hi is None or math.isnan(lo) or math.isnan(hi)
        else f"[{lo:.1f}, {hi:.1f}]"
    )
    return f"{record['mean']:.1f} {ci} (95% CI, {record['episodes']} episodes)"


def stop_reason(seeds, stop_steps, total_steps: int) -> str:
    """Why the run stopped; `stop_steps[g]`: the env step seed g stopped on a solve, or None."""
    solved = [s for s, t in zip(seeds, stop_steps) if t is not None]
    budget = [s for s, t in zip(seeds, stop_steps) if t is None]
    if not budget:
        return "stopped: every seed solved" if len(seeds) > 1 else "stopped: solved"
    if not solved:
        return f"stopped: budget of {total_steps} env steps per seed reached"
    return (
        f"stopped: seed(s) {', '.join(map(str, solved))} solved, "
        f"{', '.join(map(str, budget))} reached the budget of {total_steps} env steps"
    )


def counted_steps(group_steps, stop_steps, total: int) -> int:
    """Mean over seeds of the env steps that count: up to each seed's stop, at most `total`."""
    per_seed = [
        min(int(n), total if t is None else int(t))
        for n, t in zip(np.asarray(group_steps), stop_steps)
    ]
    return min(int(np.mean(per_seed)), total)


class Progress:
    """A tqdm bar on stderr over a training budget (env steps, episodes), or nothing at all.

    `unit` and `bar_options` (tqdm's, e.g. mininterval, smoothing) shape the bar."""

    def __init__(self, enabled: bool, total: int, label: str, *, unit: str, **bar_options):
        self.total, self.label, self.bar, self.postfix = int(total), label, None, ""
        self.enabled = enabled
        self.beside: list[int] = []  # seeds whose evaluations run beside training, in order
        self.started = self.shown_at = time.perf_counter()
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, unit=unit, desc=label, file=sys.stderr, **bar_options)

    def elapsed(self) -> float:
        """Seconds since the bar was made."""
        return time.perf_counter() - self.started

    def due(self, every_s: float) -> bool:
        """Whether `every_s` seconds have passed since the bar was last updated."""
        return time.perf_counter() - self.shown_at >= every_s

    def update(self, done: int, postfix: dict) -> None:
        """The bar at `done` of its total, `postfix` (name: text) beside it."""
        if self.bar is None:
            return
        self.shown_at = time.perf_counter()
        self.bar.n = done
        self.postfix = ", ".join(f"{k}={v}" for k, v in postfix.items())
        self.bar.set_postfix_str(self.postfix, refresh=False)
        self.bar.update(0)  # redraw at most every mininterval

    def evaluating(self, seed: int, steps: int, episodes: int, *, beside: bool = False) -> None:
        """Before a greedy evaluation: the bar (or, after the stop, a line) says what the pause
        is; or, for one that runs `beside` training (no pause), which seeds are being evaluated
        while the bar moves on."""
        if self.bar is not None and beside:
            self.beside.append(seed)
            self._describe_beside()
        elif self.bar is not None:
            self.bar.set_description_str(
                f"{self.label}: evaluating seed {seed} ({episodes} greedy episodes)", refresh=True
            )
        elif self.enabled:
            print(
                f"seed {seed}: evaluating the final parameters ({episodes} greedy episodes) ...",
                file=sys.stderr,
                flush=True,
            )

    def evaluated(self, seed: int, record: dict, *, solved: bool) -> None:
        """After a greedy evaluation: one line (above the bar while it runs), score and CI."""
        if not self.enabled:
            return
        mark = " -> solved" if solved else ""
        line = (
            f"seed {seed}: greedy evaluation at {record['env_steps']} env steps: "
            f"{format_score(record)}{mark}"
        )
        if self.bar is None:
            print(line, file=sys.stderr, flush=True)
            return
        self.bar.write(line, file=sys.stderr)
        if seed in self.beside:
            self.beside.remove(seed)
        self._describe_beside()

    def _describe_beside(self) -> None:
        """The label, and the seeds whose evaluations are still running beside training."""
        seeds = ", ".join(map(str, dict.fromkeys(self.beside)))
        text = f"{self.label} (evaluating seed {seeds} beside training)" if seeds else self.label
        self.bar.set_description_str(text, refresh=False)

    def stopped(self, done: int, reason: str) -> None:
        """End the bar where training stopped (at `done`): no ETA, the reason beside the counts."""
        if self.bar is None:
            return
        self.bar.n = done
        self.beside.clear()  # what is still running beside is after the stop: dropped
        self._describe_beside()
        self.bar.bar_format = "{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}, {rate_fmt}{postfix}]"
        self.bar.set_postfix_str("; ".join(p for p in (reason, self.postfix) if p), refresh=False)
        self.close()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
