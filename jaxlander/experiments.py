"""Issue-5 experiment helpers: the filter's process variance, and agents under conditions.

`measure_process_var` runs a controller on clean LunarLander-v3, adds the observation noise
itself (so the true x is known), and scores the Kalman filter for each candidate process
variance: RMSE of the filtered x against the true x, and calibration (mean of err^2 / P,
1 when the filter's variance is honest). `evaluate_agents` evaluates a set of agents (one per
seed) in one condition and summarises over seeds.
"""

from __future__ import annotations

import numpy as np

from jaxlander.filter import kalman_init, kalman_reset, kalman_step

PROCESS_VAR_GRID = (0.0, 1e-9, 1e-8, 3e-8, 1e-7, 3e-7, 1e-6, 1e-5)


def clean_tracks(agent, *, num_envs: int = 8, steps: int = 2000, seed: int = 0):
    """(obs (T, B, 8), first (T, B) bool: first observation of an episode) from clean envs."""
    from jaxlander.envs import make_vec_env
    from jaxlander.rollout import VecRollout
    from jaxlander.seeding import eval_env_seeds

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


def measure_process_var(tracks: dict[str, tuple], noise_sds=(0.05, 0.1), grid=PROCESS_VAR_GRID) -> list[dict]:
    """One row per (controller, noise sd, process var): rmse, raw rmse, calibration."""
    rows = []
    for name, (obs, first) in tracks.items():
        for sd in noise_sds:
            for q in grid:
                err, var = filter_errors(obs, first, sd, q)
                rows.append({"controller": name, "noise_sd": sd, "process_var": q,
                             "rmse": float(np.sqrt(np.mean(err**2))),
                             "rmse_vs_noise": float(np.sqrt(np.mean(err**2)) / sd),
                             "calibration": float(np.mean(err**2 / np.maximum(var, 1e-30))),
                             "p99_abs_err": float(np.quantile(np.abs(err), 0.99))})
    return rows


def best_process_var(rows: list[dict]) -> float:
    """The grid value with the lowest RMSE relative to the noise sd, averaged over all tracks."""
    grid = sorted({r["process_var"] for r in rows})
    score = {q: np.mean([r["rmse_vs_noise"] for r in rows if r["process_var"] == q]) for q in grid}
    return min(grid, key=score.get)


def evaluate_agents(agents: dict[int, object], condition: dict, *, episodes: int = 100,
                    eval_seed: int | None = None, num_envs: int | None = None) -> dict:
    """Evaluate one agent per training seed in one condition: per-seed figures and returns,
    and the mean over seeds with its 95% CI (over the per-seed means). eval_seed None: each
    agent's training seed, as `train` evaluates, so agents of one seed meet the same episodes."""
    from jaxlander.evaluate import evaluate
    from jaxlander.stats import mean_ci

    per_seed, returns = {}, {}
    for seed, agent in sorted(agents.items()):
        result = evaluate(agent, episodes=episodes, seed=seed if eval_seed is None else eval_seed,
                          num_envs=num_envs, **condition)
        per_seed[str(seed)] = result.as_dict()
        returns[str(seed)] = [round(float(r), 3) for r in result.returns]
    means = [d["mean"] for d in per_seed.values()]
    across = mean_ci(means)
    return {"condition": condition, "per_seed": per_seed, "returns": returns, "seed_means": means,
            "mean_over_seeds": across.mean, "ci_low_over_seeds": across.low,
            "ci_high_over_seeds": across.high}
