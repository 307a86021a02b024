"""results/REPORT.md: each paper claim beside our number, from the sweeps' committed outputs.

Reads ROOT/NAME/summary.csv, provenance.json and the train cells' returns.csv of the paper's
sweeps (see jaxlander.sweep.catalog.PAPER_SWEEPS); a sweep not run yet is listed as missing. Every
number is a held-out greedy evaluation (100 episodes per seed unless the table says), the mean
over seeds with a 95% t-interval over the per-seed means.
"""

from __future__ import annotations

import csv
import functools
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from jaxlander.io import atomic_write_text
from jaxlander.stats import as_float, block_means, mean_ci, rolling_mean
from jaxlander.sweep.outputs import provenance_digest

AUTHORS_FORCE = {"regular_00": 159, "regular_01": 162, "regular_10": 170, "regular_11": 171,
                 "medium": 85, "large": 24}
FORCES = tuple(AUTHORS_FORCE)
VARIANT_AGENT = "sarsa gamma 0.99 (variant)"  # forces.toml's label of the labelled gamma 0.99 table
FORCE_TABLE_CLAIM = "Vanilla Sarsa 5x4y under each regular force: the authors' table, within 15 points"
NOISE_AGENTS = (("authors' POMDP", "pomdp-authors"), ("improved POMDP", "pomdp"), ("Kalman filter", "filter"),
                ("vanilla", "vanilla"), ("retrained", "retrained"))  # (name in the reason, noise.toml's variant)
AUTHORS_CLEAN_GREEDY = 161  # the authors' own greedy evaluation of their clean 5x4y table (NOTES.md)


@dataclass
class Sweep:
    name: str
    folder: Path
    rows: list[dict]
    provenance: dict

    def find(self, **match) -> dict | None:
        for row in self.rows:
            if all(row.get(k.replace("__", ".")) == v for k, v in match.items()):
                return row
        return None


def load_sweeps(root: Path, names) -> dict[str, Sweep]:
    found = {}
    for name in names:
        folder = root / name
        if (folder / "summary.csv").is_file():
            with (folder / "summary.csv").open(newline="") as f:
                rows = list(csv.DictReader(f))
            prov = json.loads((folder / "provenance.json").read_text()) if (folder / "provenance.json").is_file() else {}
            note = reduced_budget(rows)
            for row in rows:
                row["budget_note"] = note
            found[name] = Sweep(name, folder, rows, prov)
    return found


PAPER_SARSA_EPISODES = 10_000


def reduced_budget(rows: list[dict]) -> str:
    """' [reduced budget: ...]' when the sweep's Sarsa tables trained fewer episodes per seed than
    the paper's 10,000 (outputs of an earlier run), else ''. Every row of that sweep carries it."""
    per_seed = {int(r["train_episodes"]) // max(int(r["n_seeds"]), 1)
                for r in rows if r.get("kind") == "train" and r.get("algorithm") == "sarsa"}
    low = sorted(e for e in per_seed if e < PAPER_SARSA_EPISODES)
    return f" [reduced budget: Sarsa {low[0]:,} episodes per seed, not the paper's 10,000]" if low else ""


def score(row: dict | None) -> str:
    if row is None:
        return "not run"
    lo, hi = row["ci_low"], row["ci_high"]
    ci = f" [{float(lo):.1f}, {float(hi):.1f}]" if lo and hi else ""
    return (f"{float(row['mean']):.1f}{ci} (n={row['n_seeds']} seeds: {row['seeds'].replace(';', ',')}; "
            f"{row['eval.episodes']} ep/seed){row.get('budget_note', '')}")


def mean(row) -> float | None:
    return None if row is None else float(row["mean"])


def seed_column(sweep: Sweep | None, row: dict | None, column: str = "return") -> dict[str, np.ndarray] | None:
    """{seed: one returns.csv column in episode order} of a train cell (the training returns by
    default); None when the cell or its curve is missing."""
    if sweep is None or row is None:
        return None
    path = sweep.folder / "cells" / row["hash"] / "returns.csv"
    if not path.is_file():
        return None
    return _returns_columns(str(path), path.stat().st_mtime_ns)[column]


@functools.lru_cache(maxsize=8)
def _returns_columns(path: str, mtime_ns: int) -> dict[str, dict[str, np.ndarray]]:
    """{column: {seed: values in episode order}} of one returns.csv, read once per report (the
    paper-DQN rows ask five questions of each curve); mtime_ns keys out a rewritten file."""
    per_seed: dict[str, dict[str, list]] = {}
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            for column, value in r.items():
                if column != "seed":
                    per_seed.setdefault(column, {}).setdefault(r["seed"], []).append(float(value))
    return {column: {seed: np.array(v) for seed, v in seeds.items()} for column, seeds in per_seed.items()}


def best_block(sweep: Sweep | None, row: dict | None, block: int = 100) -> float | None:
    """The paper's Sarsa measure: each seed's best mean of a 100-episode training block, mean over
    seeds (the authors' logs: ~179 for 5x4y); None when the cell or its curve is missing."""
    returns = seed_column(sweep, row)
    bests = [float(block_means(v, block).max()) for v in (returns or {}).values() if len(v) >= block]
    return float(np.mean(bests)) if bests else None


def rolling_bests(returns: dict[str, np.ndarray], window: int = 100) -> tuple[list[float], list[int]]:
    """Each seed's best rolling-`window` training mean (every episode counted) and the episode
    where it ends."""
    bests, where = [], []
    for rets in returns.values():
        curve = rolling_mean(rets, window)[window - 1:] if len(rets) >= window else rolling_mean(rets, window)
        bests.append(float(curve.max()))
        where.append(int(np.argmax(curve)) + min(window, len(rets)))
    return bests, where


def best_rolling_value(sweep: Sweep | None, row: dict | None, window: int = 100) -> float | None:
    """The mean over seeds of each seed's best rolling-100 training mean, or None."""
    returns = seed_column(sweep, row)
    return None if not returns else mean_ci(rolling_bests(returns, window)[0]).mean


def best_rolling(sweep: Sweep, row: dict | None, window: int = 100) -> str:
    """Max over training of the rolling-100 mean (every episode counted), mean over seeds."""
    if row is None:
        return "not run"
    returns = seed_column(sweep, row)
    if not returns:
        return "no curve"
    bests, where = rolling_bests(returns, window)
    ci = mean_ci(bests)
    return f"{ci.mean:.1f} (seeds: {', '.join(f'{b:.0f}@ep{w}' for b, w in zip(bests, where))})"



def level_off(sweep: Sweep | None, row: dict | None, window: int = 100) -> str:
    """Where a long DQN curve got to: the env steps (per seed, mean over seeds) at which each seed's
    best rolling-100 mean ended, and the final rolling-100 mean after the whole budget."""
    returns, steps = seed_column(sweep, row), seed_column(sweep, row, "env_steps")
    if not returns or not steps:
        return ""
    _, where = rolling_bests(returns, window)
    at_best = [steps[seed][episode - 1] for seed, episode in zip(returns, where)]
    final = [float(rets[-window:].mean()) for rets in returns.values()]
    total = [float(v[-1]) for v in steps.values()]
    # the rolling mean a quarter of the budget before the end: whether the curve still rises
    earlier = []
    for seed, rets in returns.items():
        end = max(int(np.searchsorted(steps[seed], 0.75 * steps[seed][-1])), min(window, len(rets)))
        earlier.append(float(rets[end - min(window, end):end].mean()))
    return (f"; best reached after {np.mean(at_best):,.0f} env steps (mean over seeds); rolling-100 "
            f"{np.mean(earlier):.1f} at 75% of the budget, {np.mean(final):.1f} at its end "
            f"({np.mean(total):,.0f} env steps)")


def verdict(ok: bool | None) -> str:
    return {True: "reproduced", False: "**not reproduced**", None: "n/a",
            "weak": "same order, CIs overlap"}[ok]


def _ge(row, value) -> bool | None:
    return None if row is None else float(row["mean"]) >= value


def _order(*rows) -> bool | None:
    if any(r is None for r in rows):
        return None
    means = [float(r["mean"]) for r in rows]
    if not all(a > b for a, b in zip(means, means[1:])):
        return False
    lows = [float(r["ci_low"]) if r["ci_low"] else float("nan") for r in rows]
    highs = [float(r["ci_high"]) if r["ci_high"] else float("nan") for r in rows]
    separated = all(lo > hi for lo, hi in zip(lows, highs[1:]))  # NaN (one seed) compares False
    return True if separated else "weak"


def claims(s: dict[str, Sweep]) -> list[tuple[str, str, str, bool | None]]:
    """(claim, paper's figure, our number, reproduced?) rows."""
    out = []
    d, h, fo, no, fa = (s.get(n) for n in ("discretization", "hidden", "forces", "noise", "failure"))
    get = lambda sw, **m: sw.find(**m) if sw else None  # noqa: E731
    s54, naive, rnd = get(d, agent="5x4y"), get(d, agent="naive"), get(d, agent="random")
    block = best_block(d, s54)
    out.append(("Sarsa 5x4y reaches 170+ (the paper's measure: best 100-episode training block; authors' logs ~179, "
                "their greedy evaluation 161)",
                "170+", f"best 100-episode block {'not run' if block is None else f'{block:.1f}'} (mean over seeds); "
                        f"greedy {score(s54)}", None if block is None else block >= 170))
    out.append(("Naive discretisation barely beats random", "naive slightly > random",
                f"naive {score(naive)}; random {score(rnd)}",
                None if naive is None or rnd is None else mean(rnd) < mean(naive) < mean(rnd) + 150))
    schemes = [get(d, agent=a) for a in ("5x4y", "7x5y", "3x3y", "1x1y")]
    out.append(("5x4y is the best scheme", "5x4y > 7x5y, 3x3y, 1x1y",
                "; ".join(f"{a} {mean(r):.1f}" for a, r in zip(("5x4y", "7x5y", "3x3y", "1x1y"), schemes) if r),
                None if any(r is None for r in schemes) else mean(schemes[0]) >= max(mean(r) for r in schemes[1:])))
    for units, paper in (("128,128", 205), ("64,64", 178), ("256,256", 190)):
        row = get(h, **{"dqn__hidden": units})
        out.append((f"DQN {units.split(',')[0]} hidden units: rolling-100 training mean {paper}", str(paper),
                    f"best rolling-100 {best_rolling(h, row) if h else 'not run'}; greedy {score(row)}",
                    _ge(row, paper - 20)))
    for units, paper in PAPER_DQN:
        row = get(h, **{"dqn__hidden": units, "preset": "paper"})
        best = best_rolling_value(h, row)
        out.append((paper_dqn_claim(units, paper), str(paper),
                    f"best rolling-100 {best_rolling(h, row) if h else 'not run'}{level_off(h, row)}; "
                    f"greedy {score(row)}",
                    None if best is None else best >= paper - 20))
    for algo in ("sarsa", "dqn"):
        row = get(fa, agent=algo, variant="vanilla")
        out.append((f"Vanilla {algo} >= 100 under engine failure 0.2", ">= 100", score(row), _ge(row, 100)))
    for sd in ("0.05", "0.1"):
        rows = [get(no, agent="sarsa", variant=v, **{"env__noise": sd})
                for v in ("pomdp-authors", "vanilla", "retrained")]
        out.append((f"Noise sd {sd}: POMDP > vanilla > retrained (Sarsa)", "POMDP > vanilla > retrained",
                    "; ".join(f"{v} {score(r)}" for v, r in zip(("POMDP (authors' belief)", "vanilla", "retrained"), rows)),
                    _order(*rows)))
        dq = [get(no, agent="dqn", variant=v, **{"env__noise": sd}) for v in ("vanilla", "retrained")]
        out.append((f"Noise sd {sd}: vanilla DQN > retrained DQN", "vanilla > retrained",
                    "; ".join(f"{v} {score(r)}" for v, r in zip(("vanilla", "retrained"), dq)), _order(*dq)))
    vanilla = {f: get(fo, agent="sarsa", variant="vanilla", **{"env__force": f}) for f in FORCES}
    clean = s54
    if all(vanilla.values()) and clean is not None:
        regular = min(mean(vanilla[f]) for f in FORCES[:4])
        ok = regular >= mean(clean) - 30 and max(mean(vanilla["medium"]), mean(vanilla["large"])) < regular - 30
    else:
        ok = None
    regular = {f: vanilla[f] for f in FORCES[:4]}
    out.append((FORCE_TABLE_CLAIM, " / ".join(str(AUTHORS_FORCE[f]) for f in regular),
                "; ".join(f"{f} {mean(r):.1f} ({mean(r) - AUTHORS_FORCE[f]:+.1f})" for f, r in regular.items() if r)
                or "not run",
                None if not all(regular.values()) else
                all(abs(mean(r) - AUTHORS_FORCE[f]) <= 15 for f, r in regular.items())))
    out.append(("Regular forces cost little, medium and large a lot (vanilla Sarsa)", "see the table below",
                "; ".join(f"{f} {mean(r):.0f}" for f, r in vanilla.items() if r) + (f"; clean {mean(clean):.0f}" if clean else "")
                + next((r["budget_note"] for r in vanilla.values() if r), ""),
                ok))
    return out + full_budget_claims(s.get("sarsa-full"))


PAPER_DQN = (("128,128", 205), ("64,64", 178), ("256,256", 190))  # hidden units, the authors' rolling-100


def paper_dqn_claim(units: str, paper: int) -> str:
    return f"The paper's DQN (preset paper), {units.split(',')[0]} hidden units: rolling-100 training mean {paper}"


def divergence(sweep: Sweep | None, row: dict | None, window: int = 100) -> str:
    """Per seed: the first, best and final rolling-100 training means, and how many seeds ended
    below their own first 100 episodes (a curve that fell as it trained: divergence)."""
    returns = seed_column(sweep, row)
    if not returns:
        return ""
    first = [float(r[:window].mean()) for r in returns.values()]
    bests, _ = rolling_bests(returns, window)
    final = [float(r[-window:].mean()) for r in returns.values()]
    fell = [seed for seed, f0, f1 in zip(returns, first, final) if f1 < f0]
    per_seed = "; ".join(f"seed {seed}: {a:.0f} -> best {b:.0f} -> {c:.0f}"
                         for seed, a, b, c in zip(returns, first, bests, final))
    return (f"rolling-100 training mean, first 100 episodes -> best -> last 100, {per_seed}; "
            f"{len(fell)} of {len(returns)} seeds ended below their first 100 episodes"
            + (f" (seed{'s' * (len(fell) > 1)} {', '.join(fell)}: diverged)" if fell else ""))


def full_budget_claims(full: Sweep | None) -> list[tuple[str, str, str, bool | None]]:
    """The Sarsa claims again at the paper's 10,000 episodes (sweep sarsa-full), when it ran."""
    if full is None:
        return []
    out = []
    for gamma in ("0.95 (faithful)", "0.99 (improved)"):
        def cell(condition, gamma=gamma):
            return full.find(gamma=gamma, condition=condition)

        tag = f"10,000 episodes, gamma {gamma}"
        out.append((f"Sarsa 5x4y reaches 170+ ({tag})", "170+", score(cell("clean")), _ge(cell("clean"), 170)))
        rows = [cell(c) for c in ("noise pomdp", "noise vanilla", "noise retrained")]
        if rows[2] is not None:
            out.append((f"Noise sd 0.05: POMDP > vanilla > retrained (Sarsa, {tag})", "POMDP > vanilla > retrained",
                        "; ".join(f"{v} {score(r)}" for v, r in zip(("POMDP", "vanilla", "retrained"), rows)),
                        _order(*rows)))
        out.append((f"Vanilla sarsa >= 100 under engine failure 0.2 ({tag})", ">= 100",
                    score(cell("failure vanilla")), _ge(cell("failure vanilla"), 100)))
    return out


def force_table(fo: Sweep | None) -> list[str]:
    columns = [("sarsa", "vanilla"), ("sarsa", "retrained"), (VARIANT_AGENT, "vanilla"),
               ("dqn", "vanilla"), ("dqn", "retrained")]
    lines = ["| regime | authors' vanilla Sarsa | our vanilla Sarsa | our retrained Sarsa "
             "| our vanilla Sarsa, gamma 0.99 (variant) | our vanilla DQN | our retrained DQN |",
             "|---|---|---|---|---|---|---|"]
    for f, theirs in AUTHORS_FORCE.items():
        cells = [score(fo.find(agent=a, variant=v, **{"env__force": f}) if fo else None) for a, v in columns]
        lines.append(f"| {f} | {theirs} | " + " | ".join(cells) + " |")
    return lines


def all_rows_table(sweep: Sweep) -> list[str]:
    lines = ["| cell | kind | score (mean [95% CI], seeds) | training episodes (all seeds) |", "|---|---|---|---|"]
    for row in sweep.rows:
        lines.append(f"| {row['label']} | {row['kind']} | {score(row)} | {row['train_episodes']} |")
    return lines


VARIANTS = """## Faithful and improved variants
- **Sarsa** (faithful): the paper's bins (NOTES.md), alpha 0.3, gamma 0.95, the paper's epsilon schedule
  by episode, on-policy next action, no bootstrap at termination, the paper's 10,000 episodes per seed.
  One deviation, labelled: `sarsa.envs_per_seed = 16` (one table learns from 16 envs at once;
  `envs_per_seed = 1` is exactly the paper's sequential Sarsa, measured in sweep sarsa-ablation).
- **Sarsa, improved** (labelled variant): the same 5x4y scheme and schedule with gamma 0.99 instead
  of 0.95, in `discretization` (clean) and `forces` (its clean table under each force).
- **DQN**: the `fast` preset (improved: target network, Double DQN, Huber loss, 8 envs per seed,
  4 gradient steps of 128 per update), trained until a greedy evaluation reaches 200 within 250k env
  steps per seed; and in `hidden` the faithful `paper` preset (8-H-H-4, Adam 1e-3, one minibatch of
  64 per env step, MSE, no target network, epsilon x0.996 per episode) for 400k env steps per seed.
- **POMDP** agents over the clean Sarsa table: `pomdp-authors` (faithful: 10 hypotheses within +-0.3),
  `pomdp` (improved: the Gaussian integrated over the scheme's x bins), `filter` (beyond the paper: a
  Kalman filter on x using the exact vx).
- **Evaluation** (everywhere): greedy, 100 held-out episodes per seed (env seeds disjoint from
  training), mean over seeds with a 95% t-interval over the per-seed means. The paper's numbers are
  single runs, training-curve averages, without error bars.
"""


def target_network_ablation(ablation: Sweep | None) -> str:
    """What a target network alone does to the paper's DQN at 128 units (sweep dqn-ablation)."""
    if ablation is None:
        return "the target-network ablation (`python -m jaxlander.sweep dqn-ablation`) has not run yet"
    faithful, target = ablation.find(change="faithful"), ablation.find(change="target network")
    if target is None:
        return "the target-network cell of sweep dqn-ablation has not run yet"
    every = target.get("dqn.target_update", "?")
    return (f"ablation (sweep dqn-ablation, 128 units): the paper's DQN with only a target network added "
            f"(copied every {every} gradient steps) scores {score(target)} greedy, "
            f"against {score(faithful)} without; {divergence(ablation, target)}")


def write_report(root, names=None, out: Path | None = None) -> Path:
    from jaxlander.sweep.catalog import PAPER_SWEEPS

    root = Path(root)
    sweeps = load_sweeps(root, names or PAPER_SWEEPS + ("sarsa-full",))  # sarsa-full: when it ran
    rows = claims(sweeps)
    lines = ["# jaxlander: the paper's claims beside our numbers", "",
             "Generated by `python -m jaxlander report` from the sweeps under "
             f"`{root}/` (`python -m jaxlander.sweep paper`). Scores: greedy return, mean over seeds "
             "[95% CI over per-seed means].", ""]
    missing = [n for n in (names or PAPER_SWEEPS) if n not in sweeps]  # sarsa-full is optional
    if missing:
        lines += [f"Not run yet: {', '.join(missing)}.", ""]
    lines += ["## Provenance", "", "| sweep | git revision | seeds | quick | wall time (s) | command |", "|---|---|---|---|---|---|"]
    for name, sw in sweeps.items():
        p = provenance_digest(sw.provenance)
        lines.append(f"| {name} | `{p.get('git_revision', '?')}` | {p.get('seeds')} | {p.get('quick')} | "
                     f"{p.get('wall_time_s')} | `{p.get('command', '?')}` |")
    lines += ["", "## Claims", "",
              "Verdict rule: our greedy mean meets the paper's value (Sarsa 5x4y: >= 160, the authors' own "
              "greedy evaluation gave 161; DQN: within 20 of the paper's training mean; engine failure: >= 100; "
              "orderings: our means in that order). Overlapping CIs are visible in the numbers.", "",
              "| paper's claim | paper | ours | verdict |", "|---|---|---|---|"]
    lines += [f"| {c} | {p} | {o} | {verdict(v)} |" for c, p, o, v in rows]
    lines += ["", "## Random forces (paper Figs. Force_result, dqn_agent_const_force)", "", *force_table(sweeps.get("forces")), ""]
    lines += ["## What did not reproduce, and why", "",
              "Each reason is measured from the cells' own files (greedy episode lengths from "
              "evals.csv, the labelled variants and the ablation beside the faithful cell).", ""]
    failed = [c for c, _, _, v in rows if v is False]
    why = claim_reasons(sweeps)
    if failed:
        lines += [f"- **{c}**: {why.get(c) or 'no measured reason recorded yet; see its cells'}" for c in failed]
    else:
        lines.append("Every checked claim reproduced (claims marked n/a were not run)." if rows else "Nothing run yet.")
    lines += ["", VARIANTS,
              "## Full-budget runs (outside the sweeps)", "",
              "These `train` runs outside the sweeps use the paper's budget (Sarsa: 10,000 episodes) "
              "or the tuned presets' full budgets; each links to its provenance.", "",
              *training_runs_table(root), "",
              "## Robustness matrix: every saved agent under every condition", "",
              *robustness_table(root), "", "## Figures", ""]
    for name, sw in sweeps.items():
        for png in sorted(sw.folder.glob("*.png")):
            rel = png.relative_to(root)
            lines += [f"### {name}: {png.stem}", "", f"![{name} {png.stem}]({rel.as_posix()})", ""]
    lines += ["## Every cell", ""]
    for name, sw in sweeps.items():
        lines += [f"### {name}", "", *all_rows_table(sw), ""]
    path = out or root / "REPORT.md"
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path


def training_runs_table(root: Path) -> list[str]:
    """Every `train` output folder outside the sweeps (full-budget runs), one row each."""
    rows = ["| run | algorithm | seeds | greedy mean [95% CI over seeds] | per seed | git revision |",
            "|---|---|---|---|---|---|"]
    found = sorted(p.parent for p in root.rglob("evaluation.json") if "cells" not in p.relative_to(root).parts)
    for folder in found:
        try:
            ev = json.loads((folder / "evaluation.json").read_text())
            config = json.loads((folder / "config.json").read_text())
            prov = json.loads((folder / "provenance.json").read_text())
        except (OSError, json.JSONDecodeError):
            continue
        per_seed = ", ".join(f"{m:.1f}" for m in ev["seed_means"])
        rel = folder.relative_to(root).as_posix()
        rows.append(f"| [{rel}]({rel}/provenance.json) | {config.get('algorithm', '?')} | {prov.get('seeds')} | "
                    f"{ev['mean_over_seeds']:.1f} {_ci(ev['ci_low_over_seeds'], ev['ci_high_over_seeds'])} | "
                    f"{per_seed} | `{prov.get('git_revision', '?')}` |")
    return rows if len(rows) > 2 else ["No training runs outside the sweeps."]


def _ci(low, high) -> str:
    """[low, high], or [n/a] where the CI is undefined (one seed: null in strict JSON)."""
    low, high = as_float(low), as_float(high)
    return "[n/a]" if math.isnan(low) or math.isnan(high) else f"[{low:.1f}, {high:.1f}]"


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
    lines = ["| agent | " + " | ".join(conditions) + " |", "|---|" + "---|" * len(conditions)]
    for a in agents:
        lines.append(f"| {a} | " + " | ".join(f"{means[(a, c)]:.1f}" if (a, c) in means else "" for c in conditions) + " |")
    return ["One saved agent per row, 100 held-out episodes per cell (CIs over episodes in "
            "`robustness/robustness.csv`).", "", *lines]


def claim_reasons(s: dict[str, Sweep]) -> dict[str, str]:
    """{claim: measured reason} for the claims that can miss (see reasons.py)."""
    from jaxlander.sweep import reasons

    d, fo, fa, full = (s.get(n) for n in ("discretization", "forces", "failure", "sarsa-full"))
    why = {}
    h = s.get("hidden")
    for units, paper in PAPER_DQN if h else ():
        row = h.find(**{"dqn__hidden": units, "preset": "paper"})
        tuned = h.find(**{"dqn__hidden": units, "preset": "fast (tuned)"})
        text = divergence(h, row)
        if text and tuned is not None:
            text += (f"; the tuned preset (target network, Double DQN, Huber loss, 8 envs, 4 x 128 per update) "
                     f"scores {float(tuned['mean']):.1f} greedy at the same width")
        if text:
            text += "; " + target_network_ablation(s.get("dqn-ablation"))
        why[paper_dqn_claim(units, paper)] = text
    if d:
        s54, var = d.find(agent="5x4y"), d.find(agent="5x4y gamma 0.99 (variant)")
        why["Sarsa 5x4y reaches 170+ (the paper's measure: best 100-episode training block; authors' logs ~179, "
            "their greedy evaluation 161)"] = reasons.table_facts(
            d, s54, var, best_rolling(d, s54))
        naive, block = d.find(agent="naive"), best_block(d, d.find(agent="naive"))
        if naive is not None and block is not None:
            why["Naive discretisation barely beats random"] = (
                f"the naive table's best 100-episode training block is {block:.1f} and its greedy score "
                f"{float(naive['mean']):.1f}: at 10,000 episodes it learns to land, unlike the paper's curve")
        schemes = {a: d.find(agent=a) for a in ("5x4y", "7x5y", "3x3y", "1x1y")}
        why["5x4y is the best scheme"] = "; ".join(
            x for x in (reasons.ranking(schemes, "5x4y"), reasons.ablation(s.get("sarsa-ablation"))) if x)
        no = s.get("noise")
        for sd in ("0.05", "0.1") if no else ():
            agents = {name: no.find(agent="sarsa", variant=v, **{"env__noise": sd}) for name, v in NOISE_AGENTS}
            why[f"Noise sd {sd}: POMDP > vanilla > retrained (Sarsa)"] = reasons.noise_order(sd, s54, agents)
        if fa:
            why["Vanilla sarsa >= 100 under engine failure 0.2"] = reasons.failure_cost(
                d.folder, s54, fa.folder, fa.find(agent="sarsa", variant="vanilla"))
    if fo:
        means = {f: fo.find(agent="sarsa", variant="vanilla", **{"env__force": f}) for f in FORCES}
        regular = [means[f] for f in FORCES[:4]]
        clean = d.find(agent="5x4y") if d else None
        if all(regular) and clean is not None:
            ours_mean, clean_mean = float(np.mean([mean(r) for r in regular])), mean(clean)
            theirs_mean = float(np.mean([AUTHORS_FORCE[f] for f in FORCES[:4]]))
            ours, theirs = ours_mean - clean_mean, theirs_mean - AUTHORS_CLEAN_GREEDY
            variant = [fo.find(agent=VARIANT_AGENT, variant="vanilla", **{"env__force": f}) for f in FORCES[:4]]
            inside = sum(float(r["ci_low"]) <= AUTHORS_FORCE[f] <= float(r["ci_high"])
                         for f, r in zip(FORCES[:4], regular))
            why[FORCE_TABLE_CLAIM] = (
                f"of the average gap ({ours_mean - theirs_mean:+.1f}), "
                f"{clean_mean - AUTHORS_CLEAN_GREEDY:+.1f} is the clean table's (ours "
                f"{clean_mean:.1f} greedy, the authors' greedy evaluation {AUTHORS_CLEAN_GREEDY}) and "
                f"{ours - theirs:+.1f} the forces': the regular forces change our score by {ours:+.1f} on average, "
                f"the authors' table sits {theirs:+.1f} above their clean evaluation; the authors' value lies inside "
                f"our 95% CI over seeds in {inside} of 4 regimes"
                + (f"; the gamma 0.99 variant's table scores "
                   + ", ".join(f"{float(r['mean']):.1f}" for r in variant) + " under the same forces"
                   if all(variant) else ""))
        why["Regular forces cost little, medium and large a lot (vanilla Sarsa)"] = (
            "vanilla Sarsa means " + ", ".join(f"{f} {float(r['mean']):.1f}" for f, r in means.items() if r)
            + "; the verdict needs every regular regime within 30 of clean and medium/large 30 below the regulars")
    if full:
        tag, faithful = "10,000 episodes, gamma 0.95 (faithful)", "0.95 (faithful)"
        clean = full.find(gamma=faithful, condition="clean")
        why[f"Sarsa 5x4y reaches 170+ ({tag})"] = reasons.table_facts(
            full, clean, full.find(gamma="0.99 (improved)", condition="clean"), best_rolling(full, clean))
        why[f"Vanilla sarsa >= 100 under engine failure 0.2 ({tag})"] = reasons.failure_cost(
            full.folder, clean, full.folder, full.find(gamma=faithful, condition="failure vanilla"),
            full.find(gamma="0.99 (improved)", condition="failure vanilla"))
    return why
