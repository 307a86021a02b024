"""How an agent flies under a condition, beside gymnasium's controller: where the points go.

python -m jaxlander.analysis.flight_behaviour --out DIR --agent A.npz [--agent B.npz]
    [--conditions force_large,force_medium] [--seed 0] [--episodes 100]

A score says how much an agent loses under a condition, not where. Under the strong forces the
lander is never still, so it never "lands" (gymnasium ends an episode with +100 only once the
body sleeps) and episodes run to the time limit; the return is then mostly the shaping reward
of where the lander sits at the end (-100 per unit of distance from the pad, -100 per unit of
speed, +10 per leg down) less the fuel. So each episode here records how it ended (landed:
the +100 end; crashed: the -100 end, a hull contact or leaving the screen; or the time limit),
the share of each chosen action (main engine 0.3 fuel per step, side engines 0.03), the share
of steps with both legs down, and the mean |x| and height over the second half of the
episode: where the lander spent its end. Greedy, `--episodes` held-out episodes on evaluation
seed `--seed` (the episodes `evaluate --seed` plays), the same for every agent. x is as observed
(noisy under a noise condition).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from jaxlander.analysis.robustness_matrix import CONDITIONS, select_conditions
from jaxlander.arguments import positive_int
from jaxlander.io import atomic_write_json, atomic_write_text, folder_error, written
from jaxlander.stats import mean_ci

CONTROLLER = "gymnasium's controller"
ACTIONS = ("noop", "left", "main", "right")  # LunarLander's discrete actions, in order
ENDS = ("landed", "crashed", "time_limit")
# An episode's figures averaged over the episodes as they are (episode_stats's keys but "end")
AVERAGED = (*(f"share_{a}" for a in ACTIONS), "share_both_legs", "abs_x_late", "height_late")
COLUMNS = (
    "agent",
    "condition",
    "eval_seed",
    "episodes",
    "mean",
    "ci_low",
    "ci_high",
    "mean_length",
    *(f"share_{e}" for e in ENDS),
    *AVERAGED,
)


def episode_stats(actions, obs, last_reward: float, truncated: bool) -> dict:
    """One episode's figures: `actions` (T,) chosen, `obs` (T, 8) after each step."""
    actions, obs = np.asarray(actions), np.asarray(obs)
    late = obs[len(obs) // 2 :]
    end = "time_limit" if truncated else ("landed" if last_reward >= 100 else "crashed")
    return {
        "end": end,
        **{f"share_{a}": float(np.mean(actions == k)) for k, a in enumerate(ACTIONS)},
        "share_both_legs": float(np.mean((obs[:, 6] > 0) & (obs[:, 7] > 0))),
        "abs_x_late": float(np.mean(np.abs(late[:, 0]))),
        "height_late": float(np.mean(late[:, 1])),
    }


def play(agent, condition: dict, *, episodes: int, seed: int, num_envs: int = 20) -> list[dict]:
    """Per episode: its return, length and `episode_stats`, on the evaluation protocol's
    held-out episodes (each sub-env plays its own quota, as in evaluate)."""
    from jaxlander.env.make import make_vec_env
    from jaxlander.env.rollout import VecRollout
    from jaxlander.env.seeding import eval_env_seeds
    from jaxlander.train.eval_protocol import episode_quotas, greedy_steps

    num_envs = min(episodes, num_envs)
    quota = episode_quotas(episodes, num_envs)
    env = make_vec_env(num_envs, **condition)
    out: list[dict] = []
    try:
        rollout = VecRollout(env, eval_env_seeds(seed, num_envs))
        steps = [([], [], 0.0) for _ in range(num_envs)]  # per sub-env: actions, obs, return
        seen = np.zeros(num_envs, dtype=np.int64)
        for actions, t in greedy_steps(agent, rollout, quota):
            for i in np.flatnonzero(~t.reset_step):
                acts, obs, ret = steps[i]
                acts.append(int(actions[i]))
                obs.append(t.obs[i])
                steps[i] = (acts, obs, ret + float(t.reward[i]))
                if t.terminated[i] or t.truncated[i]:
                    if seen[i] < quota[i]:
                        stats = episode_stats(acts, obs, float(t.reward[i]), bool(t.truncated[i]))
                        out.append({"return": steps[i][2], "length": len(acts), **stats})
                    seen[i] += 1
                    steps[i] = ([], [], 0.0)
    finally:
        env.close()
    return out


def summary_row(agent: str, condition: str, seed: int, played: list[dict]) -> dict:
    """The mean of each figure over the episodes, with the return's 95% CI."""
    score = mean_ci([p["return"] for p in played])
    row = {
        "agent": agent,
        "condition": condition,
        "eval_seed": seed,
        "episodes": len(played),
        "mean": score.mean,
        "ci_low": score.low,
        "ci_high": score.high,
        "mean_length": float(np.mean([p["length"] for p in played])),
        **{f"share_{e}": float(np.mean([p["end"] == e for p in played])) for e in ENDS},
    }
    return row | {column: float(np.mean([p[column] for p in played])) for column in AVERAGED}


def markdown(rows: list[dict]) -> str:
    head = (
        "| agent | condition | mean [95% CI] | length | landed / crashed / time limit | "
        "noop / left / main / right | both legs down | mean abs x, 2nd half | height, 2nd half |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ends = " / ".join(f"{r[f'share_{e}']:.2f}" for e in ENDS)
        acts = " / ".join(f"{r[f'share_{a}']:.2f}" for a in ACTIONS)
        lines.append(
            f"| {r['agent']} | {r['condition']} | {r['mean']:.1f} [{r['ci_low']:.1f}, "
            f"{r['ci_high']:.1f}] | {r['mean_length']:.0f} | {ends} | {acts} | "
            f"{r['share_both_legs']:.2f} | {r['abs_x_late']:.3f} | {r['height_late']:.3f} |"
        )
    return "\n".join(lines) + "\n"


def parse_args(argv):
    p = argparse.ArgumentParser(
        prog="python -m jaxlander.analysis.flight_behaviour",
        description="How saved agents and gymnasium's controller fly under conditions: how "
        "episodes end, action shares, legs down, where the lander spends the second half. "
        "Writes DIR/behaviour.csv, behaviour.md and provenance.json.",
    )
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--agent",
        action="append",
        default=[],
        metavar="AGENT.npz",
        help="a saved agent (repeatable); gymnasium's controller is always played beside them",
    )
    p.add_argument(
        "--conditions",
        default="force_medium,force_large",
        help=f"comma-separated, from: {', '.join(CONDITIONS)} (default force_medium,force_large)",
    )
    p.add_argument("--seed", type=int, default=0, help="evaluation seed (default 0)")
    p.add_argument(
        "--episodes", type=positive_int, default=100, help="episodes per condition (default 100)"
    )
    return p.parse_args(argv)


def main(argv=None) -> int:
    from jaxlander.agents.saved import AgentFileError, load_agent
    from jaxlander.env.heuristic import HeuristicAgent
    from jaxlander.provenance import provenance, recorded_path

    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        conditions = select_conditions([c.strip() for c in args.conditions.split(",")])
        agents = {recorded_path(a): load_agent(a) for a in args.agent}
    except (ValueError, OSError, AgentFileError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    agents[CONTROLLER] = HeuristicAgent()
    why = folder_error(args.out)
    if why:
        print(f"error: {why}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    rows = []
    for name, condition in conditions.items():
        for label, agent in agents.items():
            played = play(agent, condition, episodes=args.episodes, seed=args.seed)
            rows.append(summary_row(label, name, args.seed, played))
            print(markdown(rows[-1:]).splitlines()[-1], flush=True)
    out = Path(args.out)

    def write():
        from jaxlander.analysis.train_outputs import dict_rows_csv

        atomic_write_text(out / "behaviour.csv", dict_rows_csv(rows, COLUMNS))
        atomic_write_text(out / "behaviour.md", markdown(rows))
        atomic_write_json(
            out / "provenance.json",
            provenance(wall_time_s=round(time.perf_counter() - t0, 1), conditions=conditions),
        )

    return written(write, f"behaviour -> {out}/behaviour.csv")


if __name__ == "__main__":
    sys.exit(main())
