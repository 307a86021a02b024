"""python -m jaxlander evaluate PATH [env options]: the evaluation protocol on a saved agent."""

from __future__ import annotations

from jaxlander.arguments import add_agent_path, add_documented_command, positive_int, seed_int
from jaxlander.cli.errors import checked_env
from jaxlander.env.flags import add_env_args

SUMMARY = "score a saved agent: mean return over 100 unseen episodes, 95%% CI"
DESCRIPTION = """\
Score a saved agent: play --episodes episodes with its greedy policy, on env seeds that no
training run uses, and print the mean return with a 95% confidence interval and the share of
episodes scoring at least 200 (LunarLander's "solved"). The env options test it under the
paper's uncertainties. Writes nothing."""

EPILOG = """\
examples:
  python -m jaxlander evaluate results/quickstart/agents/dqn-128-128-seed0.npz
  python -m jaxlander evaluate AGENT.npz --noise 0.05 --failure 0.2 --json"""


def add_parser(sub) -> None:
    p = add_documented_command(sub, "evaluate", SUMMARY, DESCRIPTION, EPILOG)
    add_agent_path(p)
    p.add_argument(
        "--episodes",
        type=positive_int,
        default=100,
        metavar="N",
        help="episodes to play (default 100)",
    )
    p.add_argument(
        "--seed",
        type=seed_int,
        default=0,
        help="which set of unseen episodes to play (default 0); the same seed gives the "
        "same episodes and the same score",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print the result as JSON (mean, CI, episodes, share >= 200, mean length)",
    )
    add_env_args(p)
    p.set_defaults(run=run)


def run(args) -> int:
    from jaxlander.agents.saved import load_agent
    from jaxlander.train.eval_protocol import DEFAULT_EVAL_ENVS, evaluate

    options = checked_env(args, min(args.episodes, DEFAULT_EVAL_ENVS))
    agent = load_agent(args.path)
    result = evaluate(
        agent, episodes=args.episodes, seed=args.seed, backend=args.backend, options=options
    )
    if args.json:
        from jaxlander.io import json_text

        print(json_text(result.as_dict()), end="")  # strict: an undefined CI is null
    else:
        print(f"{args.path}: greedy return {result.score}; share >= 200: {result.solved_share:.0%}")
    return 0
