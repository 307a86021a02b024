"""python -m jaxlander.analysis.uncertainty: evaluate the uncertainty study's cells (resumable),
then its figures."""

from __future__ import annotations


def main(argv=None) -> int:
    """python -m jaxlander.analysis.uncertainty [--out results/uncertainty]
    [--algorithms sarsa,dqn]"""
    import argparse
    import time
    from pathlib import Path

    from jaxlander.analysis.uncertainty.study import TRAIN_DIR, run_study
    from jaxlander.analysis.uncertainty.study_figures import write_figures
    from jaxlander.io import atomic_write_json
    from jaxlander.provenance import provenance

    p = argparse.ArgumentParser(
        prog="python -m jaxlander.analysis.uncertainty", description=main.__doc__
    )
    p.add_argument("--out", default="results/uncertainty")
    p.add_argument("--train-dir", default=TRAIN_DIR)
    p.add_argument("--algorithms", default="sarsa,dqn")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--figures-only", action="store_true")
    args = p.parse_args(argv)
    out = Path(args.out)
    t0 = time.perf_counter()
    algorithms = tuple(a for a in args.algorithms.split(",") if a)
    cache_path = out / "study.json"
    if args.figures_only:
        import json

        cache = json.loads(cache_path.read_text())
    else:
        cache = run_study(cache_path, algorithms, episodes=args.episodes, train_dir=args.train_dir)
    made = write_figures(out, cache, args.train_dir)
    atomic_write_json(
        out / "provenance.json",
        provenance(
            algorithms=list(algorithms),
            episodes=args.episodes,
            train_dir=args.train_dir,
            cells=sorted(cache),
            figures=[str(m) for m in made],
            protocol="greedy, 100 held-out episodes per training seed (eval seed = training seed), "
            "95% t-interval over the seeds' means",
            wall_time_s=round(time.perf_counter() - t0, 1),
        ),
    )
    print(f"{len(cache)} cells, figures: {', '.join(m.name for m in made)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
