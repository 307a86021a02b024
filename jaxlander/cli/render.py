"""python -m jaxlander render PATH --out FILE.gif: watch a saved agent land (headless)."""

from __future__ import annotations

from jaxlander.arguments import (
    add_agent_path,
    add_documented_command,
    int_range,
    positive_int,
    seed_int,
)
from jaxlander.cli.errors import checked_env, writable_file
from jaxlander.env.flags import add_env_args

SUMMARY = "make a GIF of a saved agent landing (no display needed)"
DESCRIPTION = """\
Make an animated GIF of a saved agent playing greedy episodes, each frame showing the step and
the return so far; no display is needed. They are episodes that `evaluate` with the same --seed
plays and scores too. Writes the GIF file --out and prints each episode's return."""

EPILOG = """\
example:
  python -m jaxlander render results/quickstart/agents/dqn-128-128-seed0.npz --out landing.gif"""


def add_parser(sub) -> None:
    p = add_documented_command(sub, "render", SUMMARY, DESCRIPTION, EPILOG)
    add_agent_path(p)
    p.add_argument(
        "--out", required=True, metavar="FILE.gif", help="the GIF to write (folders are created)"
    )
    p.add_argument(
        "--episodes",
        type=positive_int,
        default=1,
        metavar="N",
        help="episodes to show, one after the other (default 1)",
    )
    p.add_argument(
        "--seed",
        type=seed_int,
        default=0,
        help="which set of unseen episodes to play, as in `evaluate` (default 0)",
    )
    p.add_argument(
        "--fps",
        type=int_range(1, 100),
        default=25,
        help="frames per second of the GIF, 1 to 100 (default 25)",
    )
    p.add_argument(
        "--frame-skip",
        type=positive_int,
        default=2,
        metavar="N",
        help="keep every N-th frame of the episode: 1 is smoothest, larger makes a smaller "
        "file (default 2)",
    )
    add_env_args(p, backend=False)
    p.set_defaults(run=run)


def run(args) -> int:
    from jaxlander.agents.saved import load_agent
    from jaxlander.analysis.episode_gifs import render_gif

    writable_file(args.out)
    options = checked_env(args)
    returns = render_gif(
        load_agent(args.path),
        args.out,
        episodes=args.episodes,
        seed=args.seed,
        fps=args.fps,
        frame_skip=args.frame_skip,
        options=options,
    )
    print(f"wrote {args.out}: returns " + ", ".join(f"{r:.1f}" for r in returns))
    return 0
