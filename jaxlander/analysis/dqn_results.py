"""python -m jaxlander.analysis.dqn_results: the DQN deliverables built from finished training
folders.

  hidden-figure RUN_DIR... --out PNG   rolling-100 training curves per hidden size (mean over
                                       seeds, 95% CI band) plus a provenance JSON beside the PNG
  publish RUN_DIR --name dqn-128       copy one seed's agent to results/agents/NAME.npz with a
                                       JSON beside it: which seed, why, every seed's scores
The published seed is the one with the best greedy evaluation *during training* (eval seeds
disjoint from the final evaluation's), so the final held-out score is not used to select it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from jaxlander.analysis.train_outputs import read_returns
from jaxlander.io import atomic_write_bytes, atomic_write_json
from jaxlander.provenance import provenance


def hidden_figure(run_dirs: list[Path], out: Path) -> dict:
    from jaxlander.analysis.plots import compare_curves_figure

    groups, sources = {}, {}
    for d in run_dirs:
        cfg = json.loads((d / "config.json").read_text())["config"]
        label = "DQN " + "-".join(str(h) for h in cfg["hidden"])
        groups[label] = [returns for _, returns in sorted(read_returns(d).items())]
        ev = json.loads((d / "evaluation.json").read_text())
        sources[label] = {
            "dir": str(d),
            "seeds": len(groups[label]),
            "final_greedy_mean_over_seeds": ev["mean_over_seeds"],
            "ci": [ev["ci_low_over_seeds"], ev["ci_high_over_seeds"]],
            "seeds_solved": ev["seeds_solved"],
            "provenance": json.loads((d / "provenance.json").read_text()),
        }
    compare_curves_figure(
        out,
        groups,
        curve="rolling",
        title="DQN hidden sizes: rolling 100-episode mean (every episode), 95% CI over seeds",
    )
    record = provenance(
        figure=str(out),
        curve="rolling mean of the previous 100 training episodes, "
        "timeouts included; band = 95% t-interval over seeds, truncated to the shortest seed",
        groups=sources,
    )
    atomic_write_json(out.with_suffix(".json"), record)
    return record


def publish(run_dir: Path, name: str, agents_dir: Path) -> dict:
    ev = json.loads((run_dir / "evaluation.json").read_text())
    from jaxlander.agents.saved import read_agent_file

    candidates = {}
    for seed, rel in ev["agent_files"].items():
        _, _, meta = read_agent_file(run_dir / rel)
        during = meta.get("evaluation", {}).get("mean", float("-inf"))
        candidates[seed] = during
    chosen = max(candidates, key=candidates.get)
    src = run_dir / ev["agent_files"][chosen]
    dst = agents_dir / f"{name}.npz"
    atomic_write_bytes(dst, src.read_bytes())
    record = provenance(
        agent=str(dst),
        source=str(src),
        seed=int(chosen),
        selection="best greedy evaluation during training (eval seeds 1000+, disjoint from the "
        "final evaluation's, the seed's own training seed)",
        training_eval_of_chosen=candidates[chosen],
        final_greedy_eval_of_chosen=ev["per_seed"][chosen],
        all_seeds={
            s: {"best_training_eval": candidates[s], "final_greedy_eval": ev["per_seed"][s]}
            for s in sorted(candidates, key=int)
        },
        mean_over_seeds=ev["mean_over_seeds"],
        ci_over_seeds=[ev["ci_low_over_seeds"], ev["ci_high_over_seeds"]],
        seeds_solved=ev["seeds_solved"],
        training_provenance=json.loads((run_dir / "provenance.json").read_text()),
        training_config=json.loads((run_dir / "config.json").read_text()),
    )
    atomic_write_json(dst.with_suffix(".json"), record)
    return record


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m jaxlander.analysis.dqn_results", description=__doc__
    )
    sub = p.add_subparsers(dest="what", required=True)
    f = sub.add_parser("hidden-figure")
    f.add_argument("runs", nargs="+", type=Path)
    f.add_argument("--out", type=Path, required=True)
    g = sub.add_parser("publish")
    g.add_argument("run", type=Path)
    g.add_argument("--name", required=True)
    g.add_argument("--agents-dir", type=Path, default=Path("results/agents"))
    args = p.parse_args(argv)
    if args.what == "hidden-figure":
        rec = hidden_figure(args.runs, args.out)
        print(
            json.dumps(
                {
                    k: {kk: vv for kk, vv in v.items() if kk != "provenance"}
                    for k, v in rec["groups"].items()
                },
                indent=1,
            )
        )
    else:
        rec = publish(args.run, args.name, args.agents_dir)
        final = rec["final_greedy_eval_of_chosen"]["mean"]
        print(f"{rec['agent']}: seed {rec['seed']}, final greedy {final:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
