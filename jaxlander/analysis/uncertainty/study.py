"""Issue-5 experiment helpers: the filter's process variance, and agents under conditions.

`measure_process_var` runs a controller on clean LunarLander-v3, adds the observation noise
itself (so the true x is known), and scores the Kalman filter for each candidate process
variance: RMSE of the filtered x against the true x, and calibration (mean of err^2 / P,
1 when the filter's variance is honest). `evaluate_agents` evaluates a set of agents (one per
seed) in one condition and summarises over seeds.
"""

from __future__ import annotations

import numpy as np

from jaxlander.agents.filter import kalman_init, kalman_reset, kalman_step

PROCESS_VAR_GRID = (0.0, 1e-9, 1e-8, 3e-8, 1e-7, 3e-7, 1e-6, 1e-5)


def clean_tracks(agent, *, num_envs: int = 8, steps: int = 2000, seed: int = 0):
    """(obs (T, B, 8), first (T, B) bool: first observation of an episode) from clean envs."""
    from jaxlander.env.make import make_vec_env
    from jaxlander.env.rollout import VecRollout
    from jaxlander.env.seeding import eval_env_seeds

    env = make_vec_env(num_envs)
    try:
        rollout = VecRollout(env, eval_env_seeds(seed, num_envs))
        obs, first = [rollout.obs.copy()], [np.ones(num_envs, bool)]
        for _ in range(steps - 1):
            t = rollout.step(agent.act(rollout.obs.astype(np.float32)))
            obs.append(t.obs.copy())
            first.append(t.reset_step.copy())
    finally:
        env.close()
    return np.array(obs, dtype=np.float64), np.array(first)


def filter_errors(obs, first, noise_sd: float, process_var: float, seed: int = 0):
    """(err (T, B), var (T, B)) of the filter fed obs with synthetic N(0, noise_sd) on x."""
    rng = np.random.default_rng(seed)
    z = obs[..., 0] + rng.normal(0.0, noise_sd, size=obs.shape[:2])
    state = kalman_init(obs.shape[1])
    errs, vars_ = [], []
    for t in range(obs.shape[0]):
        state = kalman_reset(state, first[t])
        state = kalman_step(state, z[t], obs[t, :, 2], noise_sd, process_var)
        errs.append(state.mean - obs[t, :, 0])
        vars_.append(state.var)
    return np.array(errs), np.array(vars_)


def measure_process_var(
    tracks: dict[str, tuple], noise_sds=(0.05, 0.1), grid=PROCESS_VAR_GRID
) -> list[dict]:
    """One row per (controller, noise sd, process var): rmse, raw rmse, calibration."""
    rows = []
    for name, (obs, first) in tracks.items():
        for sd in noise_sds:
            for q in grid:
                err, var = filter_errors(obs, first, sd, q)
                rows.append(
                    {
                        "controller": name,
                        "noise_sd": sd,
                        "process_var": q,
                        "rmse": float(np.sqrt(np.mean(err**2))),
                        "rmse_vs_noise": float(np.sqrt(np.mean(err**2)) / sd),
                        "calibration": float(np.mean(err**2 / np.maximum(var, 1e-30))),
                        "p99_abs_err": float(np.quantile(np.abs(err), 0.99)),
                    }
                )
    return rows


def best_process_var(rows: list[dict]) -> float:
    """The grid value with the lowest RMSE relative to the noise sd, averaged over all tracks."""
    grid = sorted({r["process_var"] for r in rows})
    score = {q: np.mean([r["rmse_vs_noise"] for r in rows if r["process_var"] == q]) for q in grid}
    return min(grid, key=score.get)


def evaluate_agents(
    agents: dict[int, object], condition: dict, *, episodes: int = 100, num_envs: int | None = None
) -> dict:
    """Evaluate one agent per training seed in one condition by the one final-evaluation rule
    (train.evaluate.evaluate_population, as `train` and the sweeps evaluate, so the study's cells
    and the retrained runs' own evaluations meet the same episodes): per-seed figures and
    returns, and the mean over seeds with its 95% CI (over the per-seed means)."""
    from jaxlander.stats import mean_ci
    from jaxlander.train.eval_protocol import evaluate_population

    per_seed, returns = {}, {}
    results = evaluate_population(
        dict(sorted(agents.items())), episodes=episodes, num_envs=num_envs, **condition
    )
    for seed, result in results.items():
        per_seed[str(seed)] = result.as_dict()
        returns[str(seed)] = [round(float(r), 3) for r in result.returns]
    means = [d["mean"] for d in per_seed.values()]
    across = mean_ci(means)
    return {
        "condition": condition,
        "per_seed": per_seed,
        "returns": returns,
        "seed_means": means,
        "mean_over_seeds": across.mean,
        "ci_low_over_seeds": across.low,
        "ci_high_over_seeds": across.high,
    }


# ---- the issue-5 study: which agents, in which conditions --------------------------------

TRAIN_DIR = "results/uncertainty/train"
AGENT_NAMES = {"sarsa": "sarsa-5x4y", "dqn": "dqn-128-128"}
STUDY_SEEDS = (0, 1, 2)
# where each algorithm's clean (vanilla) population lives, first match wins: the DQN engine's
# published 128-128 population (same settings as the queue's retrained DQN runs), else ours
CLEAN_DIRS = {
    "sarsa": (f"{TRAIN_DIR}/sarsa-clean",),
    "dqn": ("results/dqn/hidden-128", f"{TRAIN_DIR}/dqn-clean"),
}
NOISE_CONDITIONS = ("noise_0.05", "noise_0.1")
FORCE_CONDITIONS = tuple(
    f"force_{n}"
    for n in ("regular_00", "regular_01", "regular_10", "regular_11", "medium", "large")
)
# the training-run folder (under TRAIN_DIR) of the agents retrained in each condition
RETRAINED_IN = {
    "clean": "clean",
    "noise_0.05": "noise0.05",
    "noise_0.1": "noise0.1",
    "failure_0.2": "failure0.2",
    "combined": "combined",
    **{c: c.removeprefix("force_") for c in FORCE_CONDITIONS},
}
# (condition, agent variant) cells of the study; variants built from the clean agents
STUDY = {
    "sarsa": [("clean", v) for v in ("vanilla", "pomdp", "filter")]
    + [
        (c, v)
        for c in NOISE_CONDITIONS
        for v in ("vanilla", "retrained", "pomdp", "pomdp-authors", "filter", "filter-blur")
    ]
    + [("failure_0.2", v) for v in ("vanilla", "retrained")]
    + [(c, v) for c in FORCE_CONDITIONS for v in ("vanilla", "retrained")]
    + [("combined", v) for v in ("vanilla", "retrained", "filter")],
    "dqn": [("clean", v) for v in ("vanilla", "filter")]
    + [(c, v) for c in NOISE_CONDITIONS for v in ("vanilla", "retrained", "filter")]
    + [("failure_0.2", v) for v in ("vanilla", "retrained")]
    + [(c, "vanilla") for c in FORCE_CONDITIONS]
    + [("combined", v) for v in ("vanilla", "retrained", "filter")],
}


def seed_agents(folder, algorithm: str, seeds=STUDY_SEEDS) -> dict[int, object]:
    """{seed: agent} of a `train` output folder, for the given seeds."""
    from pathlib import Path

    from jaxlander.agents.saved import load_agent

    files = sorted((Path(folder) / "agents").glob(f"{AGENT_NAMES[algorithm]}-seed*.npz"))
    found = {int(f.stem.rsplit("seed", 1)[1]): f for f in files}
    return {s: load_agent(found[s]) for s in seeds if s in found}


def clean_agents(algorithm: str, train_dir=TRAIN_DIR) -> tuple[dict[int, object], str | None]:
    from pathlib import Path

    dirs = CLEAN_DIRS[algorithm] if train_dir == TRAIN_DIR else (f"{train_dir}/{algorithm}-clean",)
    for d in dirs:
        if (Path(d) / "evaluation.json").is_file():
            return seed_agents(d, algorithm), d
    return {}, None


def variant(agent, name: str, condition: dict):
    """The agent a study cell evaluates: the clean agent, or its POMDP / filtered version for
    the condition's noise sd (the paper's sd 0.05 in a noise-free condition)."""
    from jaxlander.agents.belief_agents import filter_agent, pomdp_agent

    sd = float(condition.get("noise", 0.0)) or 0.05
    if name == "vanilla":
        return agent
    if name == "pomdp":
        return pomdp_agent(agent, sd)
    if name == "pomdp-authors":
        return pomdp_agent(agent, sd, "authors")
    if name == "filter":
        return filter_agent(agent, sd)
    if name == "filter-blur":  # diagnostic: the Kalman mean with the POMDP's belief width
        from jaxlander.agents.belief_agents import SarsaFilterAgent

        return SarsaFilterAgent(agent.q, agent.scheme, sd, info=agent.info, sd_floor=sd)
    raise ValueError(
        f"unknown study variant {name!r}; known: vanilla, pomdp, pomdp-authors, filter, filter-blur"
    )


def retrained_result(algorithm: str, condition_name: str, train_dir=TRAIN_DIR) -> dict | None:
    """The `train` run's own final evaluation (the rule evaluate_agents follows too)."""
    import json
    from pathlib import Path

    from jaxlander.provenance import recorded_path

    path = Path(train_dir) / f"{algorithm}-{RETRAINED_IN[condition_name]}" / "evaluation.json"
    if not path.is_file():
        return None
    ev = json.loads(path.read_text())
    return {
        "per_seed": ev["per_seed"],
        "seed_means": ev["seed_means"],
        "mean_over_seeds": ev["mean_over_seeds"],
        "ci_low_over_seeds": ev["ci_low_over_seeds"],
        "ci_high_over_seeds": ev["ci_high_over_seeds"],
        "source": recorded_path(path),
    }


def run_study(
    out_path,
    algorithms=("sarsa", "dqn"),
    *,
    episodes: int = 100,
    train_dir=TRAIN_DIR,
    study=None,
    log=print,
) -> dict:
    """Fill the study's cells into a JSON cache at out_path (atomic after every cell; cells
    already there are kept, so the study resumes). Cells whose agents are missing are skipped."""
    import json
    import time
    from pathlib import Path

    from jaxlander.analysis.robustness_matrix import CONDITIONS
    from jaxlander.io import atomic_write_json
    from jaxlander.provenance import recorded_path

    out_path = Path(out_path)
    cache = json.loads(out_path.read_text()) if out_path.is_file() else {}
    for algorithm in algorithms:
        clean, clean_dir = clean_agents(algorithm, train_dir)
        for cond_name, name in (study or STUDY)[algorithm]:
            key = f"{algorithm}|{name}|{cond_name}"
            if key in cache:
                continue
            t0 = time.perf_counter()
            if name == "retrained":
                cell = retrained_result(algorithm, cond_name, train_dir)
            elif clean:
                condition = CONDITIONS[cond_name]
                cell = evaluate_agents(
                    {s: variant(a, name, condition) for s, a in clean.items()},
                    condition,
                    episodes=episodes,
                )
                cell["source"] = recorded_path(clean_dir)
            else:
                cell = None
            if cell is None:
                log(f"{key}: agents not there yet, skipped")
                continue
            cell.update(
                algorithm=algorithm,
                variant=name,
                condition_name=cond_name,
                wall_s=round(time.perf_counter() - t0, 1),
            )
            cache[key] = cell
            atomic_write_json(out_path, cache)
            log(
                f"{key:40s} {cell['mean_over_seeds']:7.1f} "
                f"[{cell['ci_low_over_seeds']:.1f}, {cell['ci_high_over_seeds']:.1f}] "
                f"seeds {[round(m, 1) for m in cell['seed_means']]} ({cell['wall_s']} s)"
            )
    return cache
