"""A claim's record and its verdict: the fixed vocabulary, and the two rules most claims use.

claims.py builds one Claim per paper claim from the cells' measures; paper_report.py renders them.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from enum import StrEnum


class Verdict(StrEnum):
    REPRODUCED = "reproduced"
    NOT_REPRODUCED = "not reproduced"
    OVERLAP = "same order, CIs overlap"
    NOT_MEASURED = "not measured"


VOCABULARY = (
    "Verdicts: *reproduced* when our value on the row's measure meets the rule in its measure "
    "column, **not reproduced** when it does not, *same order, CIs overlap* when our means are in "
    "the paper's order but neighbouring 95% CIs over seeds overlap, *not measured* when a cell or "
    "curve the measure needs is missing. A row without a variant label is the paper's own setting "
    "(Sarsa: gamma 0.95; DQN: the `paper` preset); a labelled variant changes what its label says."
)


@dataclass(frozen=True, kw_only=True)
class Claim:
    """One row of the report: a claim of the paper, judged on one measure of our cells."""

    id: str  # stable key, e.g. "dqn-128-rolling"; a variant's id extends its claim's
    statement: str  # the paper's claim, in words
    paper: str  # the paper's value ("170+", "205", "POMDP > vanilla > retrained")
    measure: str  # what is compared, and the rule of the verdict
    ours: str  # our value on that measure, with its seeds
    verdict: Verdict
    variant: str = ""  # "" for the paper's own setting; else what this labelled variant changes
    context: str = ""  # other figures of the same cells, shown beside ours, not judged
    reason: str = ""  # measured from the cells: why it did not reproduce (or what the numbers show)


def at_least(value: float | None, threshold: float) -> Verdict:
    if value is None:
        return Verdict.NOT_MEASURED
    return Verdict.REPRODUCED if value >= threshold else Verdict.NOT_REPRODUCED


def in_order(*rows) -> Verdict:
    """Means in the given order with every neighbouring pair's CIs apart: reproduced; in order
    with some overlapping (or undefined, one seed): same order."""
    if any(r is None for r in rows):
        return Verdict.NOT_MEASURED
    means = [r.mean for r in rows]
    if not all(a > b for a, b in itertools.pairwise(means)):
        return Verdict.NOT_REPRODUCED
    lows = [r.ci_low if r.ci_low is not None else float("nan") for r in rows]
    highs = [r.ci_high if r.ci_high is not None else float("nan") for r in rows]
    separated = all(
        lo > hi for lo, hi in zip(lows, highs[1:], strict=False)
    )  # NaN (one seed) compares False
    return Verdict.REPRODUCED if separated else Verdict.OVERLAP
