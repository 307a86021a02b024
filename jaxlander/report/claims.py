"""The paper's claims beside our numbers: each one record (Claim), written once, here.

A claim names the measure it is judged on; our value is that measure of the cells under
results/ (measures.py), its verdict one word of the fixed vocabulary (Verdict), and its reason,
measured from the same cells (reasons.py), is a field of the record: it travels with the claim,
whatever the claim's words. A labelled variant of a claim (another preset, gamma or agent) is a
row of its own whose `variant` says what differs; the paper's own setting has none. The report
(paper_report.py) only renders these records.
"""

from __future__ import annotations

import numpy as np

from jaxlander.report import reasons
from jaxlander.report.measures import (
    best_block,
    best_rolling,
    best_rolling_value,
    block_bests,
    divergence,
    level_off,
    mean,
    score,
)
from jaxlander.report.paper_values import AUTHORS_CLEAN_GREEDY, AUTHORS_FORCE, FORCES, PAPER_DQN
from jaxlander.report.verdicts import Claim, Verdict, at_least, in_order
from jaxlander.sweep.results import Sweep

VARIANT_AGENT = "sarsa-gamma0.99"  # forces.toml's id of the labelled gamma 0.99 table
NOISE_AGENTS = (
    ("authors' POMDP", "pomdp-authors"),
    ("improved POMDP", "pomdp"),
    ("Kalman filter", "filter"),
    ("vanilla", "vanilla"),
    ("retrained", "retrained"),
)  # (name in the reason, noise.toml's variant)
DQN_MARGIN = 20  # a DQN rolling-100 claim holds within this many points of the paper's value
FAST_DQN = "the tuned `fast` preset (target network, Double DQN, Huber loss, 8 envs per seed)"
GAMMA_099 = "gamma 0.99 instead of 0.95, the same scheme and schedule"


def _get(sweep: Sweep | None, **match) -> dict | None:
    return sweep.find(**match) if sweep else None


def _short(row: dict | None) -> str:
    """A mean and its CI, for context beside the judged numbers."""
    if row is None:
        return "not run"
    ci = (
        f" [{row.ci_low:.1f}, {row.ci_high:.1f}]"
        if row.ci_low is not None and row.ci_high is not None
        else ""
    )
    return f"{row.mean:.1f}{ci}"


def sarsa_reaches_170(d: Sweep | None) -> list[Claim]:
    """The abstract's 170+, on the paper's Sarsa measure; the gamma 0.99 table as a variant."""
    s54, var = _get(d, agent_id="5x4y"), _get(d, agent_id="5x4y-gamma0.99")
    out = []
    for row, variant in ((s54, ""), (var, GAMMA_099)):
        if variant and row is None:
            continue
        bests, block = block_bests(d, row), best_block(d, row)
        ours = (
            "not run"
            if row is None
            else "no curve of 100 episodes"
            if block is None
            else f"{block:.1f} (seeds: {', '.join(f'{b:.0f}' for b in bests.values())})"
        )
        out.append(
            Claim(
                id="sarsa-5x4y-170" + ("-gamma0.99" if variant else ""),
                statement="Sarsa 5x4y reaches 170+",
                paper="170+ (the authors' logs ~179; their own greedy evaluation 161)",
                measure="best 100-episode training block (each seed's best, mean over seeds); "
                "reproduced at >= 170",
                ours=ours,
                verdict=at_least(block, 170),
                variant=variant,
                context=f"greedy {score(row)}",
                reason="" if variant or d is None else reasons.table_facts(d, s54, var),
            )
        )
    return out


def naive_barely_beats_random(d: Sweep | None) -> list[Claim]:
    naive, rnd = _get(d, agent_id="naive"), _get(d, agent_id="random")
    block = best_block(d, naive)
    ok = None if naive is None or rnd is None else mean(rnd) < mean(naive) < mean(rnd) + 150
    return [
        Claim(
            id="naive-vs-random",
            statement="Naive discretisation barely beats random",
            paper="naive slightly > random",
            measure="greedy score; reproduced when naive is above random by less than 150",
            ours=f"naive {score(naive)}; random {score(rnd)}",
            verdict=Verdict.NOT_MEASURED
            if ok is None
            else Verdict.REPRODUCED
            if ok
            else Verdict.NOT_REPRODUCED,
            reason=""
            if naive is None or block is None
            else (
                f"the naive table's best 100-episode training block is {block:.1f} and its greedy "
                f"score {naive.mean:.1f}: at 10,000 episodes it learns to land, unlike "
                "the paper's curve"
            ),
        )
    ]


def best_scheme(s: dict[str, Sweep]) -> list[Claim]:
    d = s.get("discretization")
    names = ("5x4y", "7x5y", "3x3y", "1x1y")
    schemes = {a: _get(d, agent_id=a) for a in names}
    rows = list(schemes.values())
    return [
        Claim(
            id="best-scheme",
            statement="5x4y is the best scheme",
            paper="5x4y > 7x5y, 3x3y, 1x1y",
            measure="greedy score; reproduced when 5x4y's mean is the highest",
            ours="; ".join(f"{a} {mean(r):.1f}" for a, r in schemes.items() if r) or "not run",
            verdict=Verdict.NOT_MEASURED
            if any(r is None for r in rows)
            else at_least(mean(rows[0]), max(mean(r) for r in rows[1:])),
            reason="; ".join(
                x
                for x in (
                    reasons.ranking(schemes, "5x4y"),
                    reasons.ablation(s.get("sarsa-ablation")),
                )
                if x
            )
            if d
            else "",
        )
    ]


def dqn_widths(h: Sweep | None, ablation: Sweep | None) -> list[Claim]:
    """The paper's DQN (preset paper) at each width on the paper's measure; the tuned preset as a
    labelled variant on the same measure."""
    measure = (
        "best rolling-100 training mean (each seed's best, mean over seeds); reproduced within "
        f"{DQN_MARGIN} of the paper's"
    )
    out = []
    for units, paper in PAPER_DQN:
        row = _get(h, dqn__hidden=units, preset_id="paper")
        tuned = _get(h, dqn__hidden=units, preset_id="fast")
        common = {
            "statement": f"DQN {units.split(',')[0]} hidden units: rolling-100 training mean "
            f"{paper}",
            "paper": str(paper),
            "measure": measure,
        }
        out.append(
            Claim(
                id=f"dqn-{units.split(',')[0]}-rolling",
                **common,
                ours=f"{best_rolling(h, row) if h else 'not run'}{level_off(h, row)}",
                context=f"greedy {score(row)}",
                verdict=at_least(best_rolling_value(h, row), paper - DQN_MARGIN),
                reason=_dqn_reason(h, row, tuned, ablation),
            )
        )
        if tuned is not None:
            out.append(
                Claim(
                    id=f"dqn-{units.split(',')[0]}-rolling-fast",
                    **common,
                    variant=FAST_DQN,
                    ours=best_rolling(h, tuned),
                    context=f"greedy {score(tuned)}",
                    verdict=at_least(best_rolling_value(h, tuned), paper - DQN_MARGIN),
                    reason=reasons.stopped_on_solving(h, tuned),
                )
            )
    return out


def _dqn_reason(h, row, tuned, ablation) -> str:
    text = divergence(h, row)
    if text and tuned is not None:
        text += (
            "; the tuned preset (target network, Double DQN, Huber loss, 8 envs, 4 x 128 per "
            f"update) scores {tuned.mean:.1f} greedy at the same width"
        )
    return text + "; " + reasons.target_network_ablation(ablation) if text else ""


def engine_failure(s: dict[str, Sweep]) -> list[Claim]:
    d, fa, full = s.get("discretization"), s.get("failure"), s.get("sarsa-full")
    measure = "greedy score under failure 0.2 of the agent trained clean; reproduced at >= 100"
    sarsa, clean = _get(fa, agent_id="sarsa", variant_id="vanilla"), _get(d, agent_id="5x4y")
    out = [
        Claim(
            id="failure-sarsa",
            statement="Vanilla Sarsa >= 100 under engine failure 0.2",
            paper=">= 100",
            measure=measure,
            ours=score(sarsa),
            verdict=at_least(mean(sarsa), 100),
            reason=reasons.failure_cost(d.folder, clean, fa.folder, sarsa) if d and fa else "",
        )
    ]
    variant = _get(full, gamma_id="0.99", condition_id="failure-vanilla")
    if variant is not None:
        out.append(
            Claim(
                id="failure-sarsa-gamma0.99",
                statement="Vanilla Sarsa >= 100 under engine failure 0.2",
                paper=">= 100",
                measure=measure,
                variant=f"{GAMMA_099} (sweep sarsa-full)",
                ours=score(variant),
                verdict=at_least(mean(variant), 100),
                reason=reasons.failure_cost(
                    full.folder,
                    full.find(gamma_id="0.99", condition_id="clean"),
                    full.folder,
                    variant,
                ),
            )
        )
    dqn = _get(fa, agent_id="dqn", variant_id="vanilla")
    out.append(
        Claim(
            id="failure-dqn",
            statement="Vanilla DQN >= 100 under engine failure 0.2",
            paper=">= 100",
            measure=measure,
            variant=FAST_DQN,
            ours=score(dqn),
            verdict=at_least(mean(dqn), 100),
        )
    )
    return out


def noise_order(s: dict[str, Sweep]) -> list[Claim]:
    """The paper's order under noisy x, for the authors' POMDP (faithful); the improved belief
    agents beside it as context; DQN with the tuned preset."""
    d, no = s.get("discretization"), s.get("noise")
    out = []
    for sd in ("0.05", "0.1"):

        def at(agent, variant, sd=sd):
            return _get(no, agent_id=agent, variant_id=variant, env__noise=sd)

        rows = [at("sarsa", v) for v in ("pomdp-authors", "vanilla", "retrained")]
        agents = {name: at("sarsa", v) for name, v in NOISE_AGENTS}
        out.append(
            Claim(
                id=f"noise-{sd}-sarsa",
                statement=f"Noise sd {sd}: POMDP > vanilla > retrained (Sarsa)",
                paper="POMDP > vanilla > retrained",
                measure="greedy scores in that order; reproduced when neighbouring 95% CIs are "
                "apart too",
                ours="; ".join(
                    f"{v} {score(r)}"
                    for v, r in zip(("POMDP (authors' belief)", "vanilla", "retrained"), rows)
                ),
                verdict=in_order(*rows),
                context=(
                    f"improved POMDP (belief over the x bins) {_short(agents['improved POMDP'])}; "
                    f"Kalman filter {_short(agents['Kalman filter'])}"
                )
                if no
                else "",
                reason=reasons.noise_order(sd, _get(d, agent_id="5x4y"), agents) if no else "",
            )
        )
        dq = [at("dqn", v) for v in ("vanilla", "retrained")]
        out.append(
            Claim(
                id=f"noise-{sd}-dqn",
                statement=f"Noise sd {sd}: vanilla DQN > retrained DQN",
                paper="vanilla > retrained",
                measure="greedy scores in that order; reproduced when the 95% CIs are apart too",
                variant=FAST_DQN,
                ours="; ".join(f"{v} {score(r)}" for v, r in zip(("vanilla", "retrained"), dq)),
                verdict=in_order(*dq),
            )
        )
    return out


def random_forces(s: dict[str, Sweep]) -> list[Claim]:
    """The authors' force table (vanilla Sarsa, greedy) regime by regime, and its shape."""
    d, fo = s.get("discretization"), s.get("forces")
    vanilla = {f: _get(fo, agent_id="sarsa", variant_id="vanilla", env__force=f) for f in FORCES}
    regular, clean = {f: vanilla[f] for f in FORCES[:4]}, _get(d, agent_id="5x4y")
    table = Claim(
        id="forces-table",
        statement="Vanilla Sarsa 5x4y under each regular force: the authors' table",
        paper=" / ".join(str(AUTHORS_FORCE[f]) for f in regular),
        measure="greedy score per regime; reproduced when every regime is within 15 points of the "
        "authors'",
        ours="; ".join(
            f"{f} {mean(r):.1f} ({mean(r) - AUTHORS_FORCE[f]:+.1f})"
            for f, r in regular.items()
            if r
        )
        or "not run",
        verdict=Verdict.NOT_MEASURED
        if not all(regular.values())
        else Verdict.REPRODUCED
        if all(abs(mean(r) - AUTHORS_FORCE[f]) <= 15 for f, r in regular.items())
        else Verdict.NOT_REPRODUCED,
        reason=_force_gap(fo, regular, clean),
    )
    if all(vanilla.values()) and clean is not None:
        low = min(mean(vanilla[f]) for f in FORCES[:4])
        ok = (
            low >= mean(clean) - 30
            and max(mean(vanilla["medium"]), mean(vanilla["large"])) < low - 30
        )
        shape = Verdict.REPRODUCED if ok else Verdict.NOT_REPRODUCED
    else:
        shape = Verdict.NOT_MEASURED
    cost = Claim(
        id="forces-shape",
        statement="Regular forces cost little, medium and large a lot (vanilla Sarsa)",
        paper="see the table below",
        measure="greedy score; reproduced when every regular regime is within 30 of clean and "
        "medium and "
        "large are 30 below the regulars",
        ours="; ".join(f"{f} {mean(r):.0f}" for f, r in vanilla.items() if r)
        + (f"; clean {mean(clean):.0f}" if clean else "")
        + next((r.note for r in vanilla.values() if r), ""),
        verdict=shape,
        reason="vanilla Sarsa means "
        + ", ".join(f"{f} {r.mean:.1f}" for f, r in vanilla.items() if r)
        if fo
        else "",
    )
    return [table, cost]


def _force_gap(fo: Sweep | None, regular: dict, clean: dict | None) -> str:
    """How much of the gap to the authors' table is the clean table's, and how much the forces'."""
    if not all(regular.values()) or clean is None:
        return ""
    ours_mean, clean_mean = float(np.mean([mean(r) for r in regular.values()])), mean(clean)
    theirs_mean = float(np.mean([AUTHORS_FORCE[f] for f in regular]))
    ours, theirs = ours_mean - clean_mean, theirs_mean - AUTHORS_CLEAN_GREEDY
    variant = [fo.find(agent_id=VARIANT_AGENT, variant_id="vanilla", env__force=f) for f in regular]
    inside = sum(r.ci_low <= AUTHORS_FORCE[f] <= r.ci_high for f, r in regular.items())
    return (
        f"of the average gap ({ours_mean - theirs_mean:+.1f}), "
        f"{clean_mean - AUTHORS_CLEAN_GREEDY:+.1f} is the clean table's (ours {clean_mean:.1f} "
        f"greedy, the authors' greedy evaluation {AUTHORS_CLEAN_GREEDY}) and {ours - theirs:+.1f} "
        f"the forces': the regular forces change our score by {ours:+.1f} on average, the authors' "
        f"table sits {theirs:+.1f} above their clean evaluation; the authors' value lies inside "
        f"our 95% CI over seeds in {inside} of 4 regimes"
        + (
            "; the gamma 0.99 variant's table scores "
            + ", ".join(f"{r.mean:.1f}" for r in variant)
            + " under the same forces"
            if all(variant)
            else ""
        )
    )


def paper_claims(s: dict[str, Sweep]) -> tuple[Claim, ...]:
    """Every claim of the paper, once, in the report's order; ValueError if one appears twice."""
    d = s.get("discretization")
    claims = (
        *sarsa_reaches_170(d),
        *naive_barely_beats_random(d),
        *best_scheme(s),
        *dqn_widths(s.get("hidden"), s.get("dqn-ablation")),
        *engine_failure(s),
        *noise_order(s),
        *random_forces(s),
    )
    for key in ("id", "row"):
        seen = [c.id if key == "id" else (c.statement, c.variant) for c in claims]
        twice = sorted({k for k in seen if seen.count(k) > 1}, key=str)
        if twice:
            raise ValueError(f"claims stated twice ({key}): {twice}")
    return claims
