"""What a condition allows at all: a clairvoyant search over action sequences, episode by episode.

python -m jaxlander.analysis.action_search --out DIR [--conditions large,medium,failure_0.2]
    [--episodes 10] [--first-seed 0] [--candidates 16] [--replan 25] [--horizon 100]
    [--base AGENT.npz]

Every random draw of an episode (terrain, the start push, the random force, engine failure) comes
from streams seeded at reset and drawn whatever the actions are, so the episode replays exactly
from its seed and an action prefix. The search uses that: every `replan` steps it resets K
sub-envs of lean (gymnasium's physics, bit for bit) to the episode's seed, replays the actions
chosen so far, lets each sub-env try its own continuation for `replan + horizon` steps, and keeps
the first `replan` actions of the one that collected the most reward (model-predictive control
by random shooting, with a simulator that also knows the future forces). The continuations are
the previous best plan, engines off throughout, and a base policy with random actions mixed in at
rates from 0 to 1 (each held for 4 steps): gymnasium's hand-written controller, or a saved agent
(`--base`, e.g. results/agents/dqn-robust.npz, acting greedily), which lands where the
controller crashes (under engine failure).

Knowing the future is more than any agent can, so a score the search cannot reach is out of
reach for every policy that this kind of search would find; a score it reaches is not a proof
that an agent can. The base policy alone plays the same episodes as the baseline, in the same run.
"""

from __future__ import annotations

import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from jaxlander.arguments import documented_parser, names_from, positive_int, seed_int

MAX_STEPS = 1000  # LunarLander-v3's time limit
HOLD = 4  # env steps a random action of a continuation is held for
# The conditions searched by default: those no agent and no controller brings to its target.
CONDITIONS = {
    "force_large": {"force": "large"},
    "force_medium": {"force": "medium"},
    "failure_0.2": {"failure": 0.2},
    "clean": {},
}


@dataclass(frozen=True)
class SearchConfig:
    candidates: int = 16  # sub-envs, one continuation each
    replan: int = 25  # env steps committed per search
    horizon: int = 100  # env steps each continuation looks beyond them


@dataclass(frozen=True)
class Episode:
    seed: int
    ret: float  # the return of the committed actions, replayed on their own
    length: int
    outcome: str  # "landed", "crashed" or "time limit"


def _outcome(terminated: bool, last_reward: float) -> str:
    """gymnasium ends an episode with +100 for coming to rest, -100 for a crash or flying off."""
    if not terminated:
        return "time limit"
    return "landed" if last_reward > 0 else "crashed"


def play(condition: dict, seed: int, actions) -> Episode:
    """The committed actions replayed on one env from the episode's seed."""
    from jaxlander.env.make import make_vec_env

    env = make_vec_env(1, backend="lean", **condition)
    env.reset(seed=[seed])
    ret = 0.0
    for t, a in enumerate(actions):
        _, r, term, trunc, _ = env.step(np.array([a]))
        ret += float(r[0])
        if term[0] or trunc[0]:
            return Episode(seed, ret, t + 1, _outcome(bool(term[0]), float(r[0])))
    return Episode(seed, ret, len(actions), "unfinished")


def base_policy(path: Path | None):
    """The continuations' policy: gymnasium's controller, or the saved agent at `path`."""
    if path is None:
        from jaxlander.env.heuristic import HeuristicAgent

        return HeuristicAgent()
    from jaxlander.agents.saved import load_agent

    return load_agent(path)


def base_episode(condition: dict, seed: int, agent) -> Episode:
    """The base policy alone, on the same episode (the baseline)."""
    from jaxlander.env.make import make_vec_env

    env, actions = make_vec_env(1, backend="lean", **condition), []
    obs, _ = env.reset(seed=[seed])
    for _ in range(MAX_STEPS):
        actions.append(int(agent.act(obs)[0]))
        obs, _, term, trunc, _ = env.step(np.array(actions[-1:]))
        if term[0] or trunc[0]:
            break
    return play(condition, seed, actions)


def _continuations(env, obs, steps: int, plan: list[int], rng, base) -> tuple[np.ndarray, ...]:
    """(reward sums (K,), actions (K, steps)) of K continuations from K copies of one state:
    sub-env 0 follows `plan` (then the base policy), sub-env 1 leaves the engines off (the
    fastest way down), sub-env k > 1 mixes random actions into the base policy's at rate
    k / (K - 1)."""
    k = len(obs)
    rate = np.linspace(0.0, 1.0, k)
    random_actions = rng.integers(0, 4, (steps // HOLD + 1, k)).repeat(HOLD, axis=0)
    take_random = rng.random((steps // HOLD + 1, k)).repeat(HOLD, axis=0) < rate
    total, alive = np.zeros(k), np.ones(k, bool)
    actions = np.zeros((k, steps), np.int64)
    for t in range(steps):
        a = np.where(take_random[t], random_actions[t], np.asarray(base.act(obs)))
        if t < len(plan):
            a[0] = plan[t]
        a[1:2] = 0
        actions[:, t] = a
        obs, r, term, trunc, _ = env.step(a)
        total += np.where(alive, r, 0.0)
        alive &= ~(term | trunc)
        if not alive.any():
            break
    return total, actions


def search_episode(condition: dict, seed: int, config: SearchConfig, rng, base) -> Episode:
    """The search's episode: every `replan` steps, K continuations from the replayed prefix."""
    from jaxlander.env.make import make_vec_env

    env = make_vec_env(config.candidates, backend="lean", **condition)
    committed: list[int] = []
    plan: list[int] = []
    while len(committed) < MAX_STEPS:
        obs, _ = env.reset(seed=[seed] * config.candidates)
        ended = False
        for a in committed:  # every sub-env back to the same state
            obs, _, term, trunc, _ = env.step(np.full(config.candidates, a))
            if term[0] or trunc[0]:  # the best continuation ended inside its committed steps
                ended = True
                break
        if ended:
            break
        steps = min(config.replan + config.horizon, MAX_STEPS - len(committed))
        totals, actions = _continuations(env, obs, steps, plan, rng, base)
        best = actions[int(np.argmax(totals))]
        committed += best[: config.replan].tolist()
        plan = best[config.replan :].tolist()
    return play(condition, seed, committed[:MAX_STEPS])


def summary(episodes: list[Episode]) -> dict:
    from jaxlander.stats import mean_ci

    s = mean_ci(np.array([e.ret for e in episodes]))
    outcomes = [e.outcome for e in episodes]
    return {
        "mean": s.mean,
        "ci_low": s.low,
        "ci_high": s.high,
        "episodes": len(episodes),
        "share_ge_200": float(np.mean([e.ret >= 200 for e in episodes])),
        "landed": outcomes.count("landed"),
        "crashed": outcomes.count("crashed"),
        "time_limit": outcomes.count("time limit"),
        "mean_length": float(np.mean([e.length for e in episodes])),
    }


def parse_args(argv):
    p = documented_parser("python -m jaxlander.analysis.action_search", __doc__)
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument(
        "--conditions",
        type=names_from(tuple(CONDITIONS), "conditions"),
        default=tuple(CONDITIONS)[:3],
        help=f"comma-separated, from: {', '.join(CONDITIONS)} (default the first three)",
    )
    p.add_argument("--episodes", type=positive_int, default=10, help="per condition (default 10)")
    p.add_argument(
        "--first-seed", type=seed_int, default=0, help="episode seeds from here on (default 0)"
    )
    d = SearchConfig()
    p.add_argument("--candidates", type=positive_int, default=d.candidates, help="K (default 16)")
    p.add_argument("--replan", type=positive_int, default=d.replan, help="(default 25)")
    p.add_argument("--horizon", type=positive_int, default=d.horizon, help="(default 100)")
    p.add_argument(
        "--base",
        type=Path,
        default=None,
        metavar="AGENT",
        help="a saved agent (.npz) as the base policy (default gymnasium's controller)",
    )
    return p.parse_args(argv)


def _rows(condition: str, method: str, episodes: list[Episode]) -> list[dict]:
    return [{"condition": condition, "method": method, **asdict(e)} for e in episodes]


def main(argv=None) -> int:
    from jaxlander.analysis.train_outputs import dict_rows_csv
    from jaxlander.io import atomic_write_json, atomic_write_text, folder_error, written
    from jaxlander.provenance import provenance

    args = parse_args(sys.argv[1:] if argv is None else argv)
    config = SearchConfig(args.candidates, args.replan, args.horizon)
    try:
        base = base_policy(args.base)
    except (OSError, ValueError) as exc:
        print(f"error: --base: {exc}", file=sys.stderr)
        return 2
    label = "controller" if args.base is None else "agent"
    why = folder_error(args.out)
    if why:
        print(f"error: {why}", file=sys.stderr)
        return 2
    seeds = range(args.first_seed, args.first_seed + args.episodes)
    rows, summaries, t0 = [], [], time.perf_counter()
    for name in args.conditions:
        condition, rng = CONDITIONS[name], np.random.default_rng(args.first_seed)
        searched = [_logged(name, search_episode(condition, s, config, rng, base)) for s in seeds]
        for method, episodes in (
            (label, [base_episode(condition, s, base) for s in seeds]),
            (f"search over the {label}", searched),
        ):
            rows += _rows(name, method, episodes)
            summaries.append({"condition": name, "method": method, **summary(episodes)})
            _print_summary(summaries[-1])
    about = provenance(
        search=asdict(config),
        base="gymnasium's controller" if args.base is None else str(args.base),
        episode_seeds=list(seeds),
        wall_time_s=round(time.perf_counter() - t0, 1),
    )

    def write():
        atomic_write_text(args.out / "episodes.csv", dict_rows_csv(rows, rows[0]))
        atomic_write_text(args.out / "summary.csv", dict_rows_csv(summaries, summaries[0]))
        atomic_write_json(args.out / "provenance.json", about)

    return written(write, f"action search -> {args.out}/summary.csv")


def _logged(condition: str, episode: Episode) -> Episode:
    print(
        f"  {condition} seed {episode.seed}: {episode.ret:.1f} ({episode.outcome}, "
        f"{episode.length} steps)",
        flush=True,
    )
    return episode


def _print_summary(s: dict) -> None:
    print(
        f"{s['condition']:14s} {s['method']:10s} {s['mean']:7.1f} [{s['ci_low']:.1f}, "
        f"{s['ci_high']:.1f}] >=200 {s['share_ge_200']:.2f}; landed {s['landed']}, crashed "
        f"{s['crashed']}, time limit {s['time_limit']}; mean length {s['mean_length']:.0f}",
        flush=True,
    )


if __name__ == "__main__":
    sys.exit(main())
