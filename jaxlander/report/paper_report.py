"""results/REPORT.md: each paper claim beside our number, from the sweeps' committed outputs.

Reads ROOT/NAME/summary.csv, provenance.json and the train cells' returns.csv of the paper's
sweeps (see jaxlander.sweep.catalog.PAPER_SWEEPS); a sweep not run yet is listed as missing. The
claims are records built in claims.py (measures.py reads the cells, reasons.py explains a miss);
this module renders them, with the force table, the runs outside the sweeps, the robustness
matrix, the figures and every cell. Scores are held-out greedy evaluations (100 episodes per seed
unless the table says), the mean over seeds with a 95% t-interval over the per-seed means.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

from jaxlander.env.seeding import final_eval_seed
from jaxlander.io import atomic_write_text
from jaxlander.report.claims import VARIANT_AGENT, paper_claims
from jaxlander.report.measures import PAPER_SARSA_EPISODES, load_paper_sweeps, score
from jaxlander.report.paper_values import AUTHORS_FORCE
from jaxlander.report.verdicts import VOCABULARY, Claim, Verdict
from jaxlander.sweep.display import interval_text
from jaxlander.sweep.results import Sweep
from jaxlander.sweep.sweep_outputs import provenance_digest


def claim_row(c: Claim) -> str:
    """One claim as a table row: the claim (and the variant it is), measure, paper, ours,
    verdict."""
    what = c.statement + (f" *(labelled variant: {c.variant})*" if c.variant else "")
    ours = c.ours + (f"; context: {c.context}" if c.context else "")
    verdict = f"**{c.verdict}**" if c.verdict is Verdict.NOT_REPRODUCED else str(c.verdict)
    return f"| {what} | {c.measure} | {c.paper} | {ours} | {verdict} |"


def claims_table(claims) -> list[str]:
    return [
        VOCABULARY,
        "",
        "| paper's claim | measure (verdict rule) | paper | ours | verdict |",
        "|---|---|---|---|---|",
        *(claim_row(c) for c in claims),
    ]


def misses(claims) -> list[str]:
    """Each claim that did not reproduce, with the reason its record carries."""
    failed = [c for c in claims if c.verdict is Verdict.NOT_REPRODUCED]
    if not failed:
        return ["Every measured claim reproduced." if claims else "Nothing run yet."]
    return [
        f"- **{c.statement}**{f' *(labelled variant: {c.variant})*' if c.variant else ''}: "
        f"{c.reason or 'no measured reason recorded yet; see its cells'}"
        for c in failed
    ]


def force_table(fo: Sweep | None) -> list[str]:
    columns = [
        ("sarsa", "vanilla"),
        ("sarsa", "retrained"),
        (VARIANT_AGENT, "vanilla"),
        ("dqn", "vanilla"),
        ("dqn", "retrained"),
    ]
    lines = [
        "| regime | authors' vanilla Sarsa | our vanilla Sarsa | our retrained Sarsa "
        "| our vanilla Sarsa, gamma 0.99 (variant) | our vanilla DQN | our retrained DQN |",
        "|---|---|---|---|---|---|---|",
    ]
    for f, theirs in AUTHORS_FORCE.items():
        cells = [
            score(fo.find(agent_id=a, variant_id=v, **{"env__force": f}) if fo else None)
            for a, v in columns
        ]
        lines.append(f"| {f} | {theirs} | " + " | ".join(cells) + " |")
    return lines


VARIANTS = """## Faithful and improved variants
- **Sarsa** (faithful): the paper's bins (NOTES.md), alpha 0.3, gamma 0.95, the paper's \
epsilon schedule
  by episode, on-policy next action, no bootstrap at termination, the paper's 10,000 episodes \
per seed.
  One deviation, labelled: `sarsa.envs_per_seed = 16` (one table learns from 16 envs at once;
  `envs_per_seed = 1` is exactly the paper's sequential Sarsa, measured in sweep sarsa-ablation).
- **Sarsa, improved** (labelled variant): the same 5x4y scheme and schedule with gamma 0.99 instead
  of 0.95, in `discretization` (clean) and `forces` (its clean table under each force).
- **DQN**: the `fast` preset (improved: target network, Double DQN, Huber loss, 8 envs per seed,
  4 gradient steps of 128 per update), trained until a greedy evaluation reaches 200 within 250k env
  steps per seed; and in `hidden` the faithful `paper` preset (8-H-H-4, Adam 1e-3, one minibatch of
  64 per env step, MSE, no target network, epsilon x0.996 per episode) for 400k env steps per seed.
- **POMDP** agents over the clean Sarsa table: `pomdp-authors` (faithful: 10 hypotheses \
within +-0.3),
  `pomdp` (improved: the Gaussian integrated over the scheme's x bins), `filter` (beyond the \
paper: a
  Kalman filter on x using the exact vx).
- **Evaluation** (everywhere): greedy, 100 held-out episodes per seed (env seeds disjoint from
  training), mean over seeds with a 95% t-interval over the per-seed means. The paper's numbers are
  single runs, training-curve averages, without error bars.
"""


def generalist_lines(robust: Sweep | None) -> list[str]:
    """The section on sweep robust (beyond the paper), when it ran."""
    from jaxlander.report.generalist import section

    body = section(robust.rows, robust.folder) if robust is not None else []
    if not body:
        return []
    return [
        "## Beyond the paper: one generalist DQN for every condition (sweep robust)",
        "",
        *body,
        "",
    ]


def write_report(root, names=None, out: Path | None = None) -> Path:
    from jaxlander.sweep.catalog import PAPER_SWEEPS

    root = Path(root)
    sweeps = load_paper_sweeps(
        root, names or PAPER_SWEEPS + ("sarsa-full",)
    )  # sarsa-full: when it ran
    claims = paper_claims(sweeps)
    lines = [
        "# jaxlander: the paper's claims beside our numbers",
        "",
        f"Generated by `python -m jaxlander report` from the sweeps under `{root}/` (`python -m "
        "jaxlander.sweep paper`). Scores: greedy return, mean over seeds "
        "[95% CI over per-seed means].",
        "",
    ]
    missing = [n for n in (names or PAPER_SWEEPS) if n not in sweeps]  # sarsa-full is optional
    if missing:
        lines += [f"Not run yet: {', '.join(missing)}.", ""]
    lines += provenance_section(sweeps)
    lines += ["", "## Claims", "", *claims_table(claims)]
    lines += [
        "",
        "## Random forces (paper Figs. Force_result, dqn_agent_const_force)",
        "",
        *force_table(sweeps.get("forces")),
        "",
    ]
    lines += [
        "## What did not reproduce, and why",
        "",
        "Each reason is measured from the cells' own files (greedy episode lengths from "
        "evals.csv, the labelled variants and the ablation beside the faithful cell).",
        "",
    ]
    lines += [*misses(claims), "", VARIANTS, *training_runs_section(root)]
    lines += [
        *generalist_lines(sweeps.get("robust")),
        "## Robustness matrix: every saved agent under every condition",
        "",
        *robustness_table(root),
        "",
    ]
    lines += figures_section(sweeps, root) + every_cell_section(sweeps, root)
    path = out or root / "REPORT.md"
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path


def provenance_section(sweeps: dict[str, Sweep]) -> list[str]:
    """Each sweep's revision, seeds, budget, wall time and command."""
    lines = [
        "## Provenance",
        "",
        "| sweep | git revision | seeds | quick | wall time (s) | command |",
        "|---|---|---|---|---|---|",
    ]
    for name, sw in sweeps.items():
        p = provenance_digest(sw.provenance)
        lines.append(
            f"| {name} | `{p.get('git_revision', '?')}` | {p.get('seeds')} | {p.get('quick')} | "
            f"{p.get('wall_time_s')} | `{p.get('command', '?')}` |"
        )
    return lines


def training_runs_section(root: Path) -> list[str]:
    return [
        "## Training runs outside the sweeps",
        "",
        "These `train` runs came before or beside the sweeps; each links to its provenance. Their "
        "budgets are read from config.json: a Sarsa run under the paper's "
        f"{PAPER_SARSA_EPISODES:,} episodes says reduced, and its score is not the paper's claim "
        "(the sweeps' cells are). 'Evaluated on' is read from each run's evaluation.json: runs "
        "made before the one evaluation rule played every seed's agent on eval seed 0 and were "
        "not rerun (seed 0's score is the same under both rules).",
        "",
        *training_runs_table(root),
        "",
    ]


def figures_section(sweeps: dict[str, Sweep], root: Path) -> list[str]:
    """Every sweep's PNG figures, linked relative to the report."""
    lines = ["## Figures", ""]
    for name, sw in sweeps.items():
        for png in sorted(sw.folder.glob("*.png")):
            rel = png.relative_to(root)
            lines += [f"### {name}: {png.stem}", "", f"![{name} {png.stem}]({rel.as_posix()})", ""]
    return lines


def every_cell_section(sweeps: dict[str, Sweep], root: Path) -> list[str]:
    """Where each sweep's every cell is: its summary.csv (settings, seeds, score per cell)."""
    lines = [
        "## Every cell",
        "",
        "Each sweep's summary.csv holds every cell: its settings, seeds, the score of each seed "
        "and over seeds, and its hash (the folder `cells/<hash>/` with its `cell.json`).",
        "",
        "| sweep | cells | trained | evaluated only | summary |",
        "|---|---|---|---|---|",
    ]
    for name, sw in sweeps.items():
        trained = sum(r["kind"] == "train" for r in sw.rows)
        link = (sw.folder / "summary.csv").relative_to(root).as_posix()
        lines.append(
            f"| {name} | {len(sw.rows)} | {trained} | {len(sw.rows) - trained} | [{link}]({link}) |"
        )
    return lines + [""]


def training_runs_table(root: Path) -> list[str]:
    """Every `train` output folder outside the sweeps (full-budget runs), one row each."""
    rows = [
        "| run | algorithm | budget per seed | seeds | greedy mean [95% CI over seeds] | per seed "
        "| evaluated on | git revision |",
        "|---|---|---|---|---|---|---|---|",
    ]
    found = sorted(
        p.parent for p in root.rglob("evaluation.json") if "cells" not in p.relative_to(root).parts
    )
    for folder in found:
        try:
            ev = json.loads((folder / "evaluation.json").read_text())
            config = json.loads((folder / "config.json").read_text())
            prov = json.loads((folder / "provenance.json").read_text())
        except (OSError, json.JSONDecodeError):
            continue
        per_seed = ", ".join(f"{m:.1f}" for m in ev["seed_means"])
        rel = folder.relative_to(root).as_posix()
        rows.append(
            f"| [{rel}]({rel}/provenance.json) | {config.get('algorithm', '?')} | "
            f"{_training_budget(config)} | {prov.get('seeds')} | {ev['mean_over_seeds']:.1f} "
            f"{interval_text(ev['ci_low_over_seeds'], ev['ci_high_over_seeds'])} | {per_seed} | "
            f"{_evaluation_rule(ev)} | `{prov.get('git_revision', '?')}` |"
        )
    return rows if len(rows) > 2 else ["No training runs outside the sweeps."]


def _training_budget(config: dict) -> str:
    """A run's training budget as its config.json states it, labelled where a Sarsa run trained
    for fewer episodes than the paper's."""
    trainer = config.get("config", {})
    if trainer.get("episodes") is not None:
        episodes = trainer["episodes"]
        reduced = " (reduced)" if episodes < PAPER_SARSA_EPISODES else ""
        return f"{episodes:,} episodes{reduced}"
    if trainer.get("total_steps") is not None:
        return f"{trainer['total_steps']:,} env steps"
    return "?"


def _evaluation_rule(evaluation: dict) -> str:
    """Whether a run's final evaluation followed the one rule (each agent on its own training
    seed's held-out episodes) or an earlier one, read from the eval seeds it recorded."""
    used = {int(s): r.get("eval_seed") for s, r in evaluation.get("per_seed", {}).items()}
    if not used:
        return "?"
    if all(e == final_eval_seed(s) for s, e in used.items()):
        return "own seed's held-out episodes"
    return "earlier rule: eval seeds " + ", ".join(str(used[s]) for s in sorted(used))


MATRIX_COLUMNS = 6  # conditions per table of the robustness matrix


def robustness_table(root: Path) -> list[str]:
    """The robustness matrix (mean returns), when `python -m jaxlander robustness` wrote one."""
    path = root / "robustness" / "robustness.csv"
    if not path.is_file():
        return ["No robustness matrix yet (`python -m jaxlander robustness`)."]
    with open(path, newline="") as f:
        cells = list(csv.DictReader(f))
    agents = list(dict.fromkeys(c["agent"] for c in cells))
    conditions = list(dict.fromkeys(c["condition"] for c in cells))
    means = {(c["agent"], c["condition"]): float(c["mean"]) for c in cells}
    lines = [robustness_note(cells)]
    for start in range(0, len(conditions), MATRIX_COLUMNS):  # a reader's table stays narrow
        part = conditions[start : start + MATRIX_COLUMNS]
        lines += ["", "| agent | " + " | ".join(part) + " |", "|---|" + "---|" * len(part)]
        lines += [
            f"| {a} | "
            + " | ".join(f"{means[(a, c)]:.1f}" if (a, c) in means else "" for c in part)
            + " |"
            for a in agents
        ]
    return lines


def robustness_note(cells: list[dict]) -> str:
    """What a row and an entry of the matrix are, from its CSV: a sweep cell's seeds (CI over the
    seed means) or one agent (CI over its episodes), and the episodes per seed."""
    over = {c.get("ci_over") or "episodes" for c in cells}
    per_seed = (
        "/".join(sorted({c["episodes"] for c in cells if c.get("episodes")}, key=int)) or "100"
    )
    if over == {"seeds"}:
        rows = (
            "Each row is a sweep cell's agents: the mean over its seeds, each seed's agent on its "
            "own held-out episodes"
        )
    elif over == {"episodes"}:
        rows = "One agent per row"
    else:
        rows = (
            "A row is a sweep cell's agents (the mean over its seeds) or one agent "
            "(the mean of its episodes)"
        )
    return (
        f"{rows}; {per_seed} held-out episodes per seed and condition (95% CIs over "
        f"{' or '.join(sorted({'seeds': 'seed means', 'episodes': 'episodes'}[o] for o in over))} "
        "in `robustness/robustness.csv`)."
    )
