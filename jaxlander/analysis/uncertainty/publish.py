"""python -m jaxlander.analysis.uncertainty.publish: the belief agents as saved agent files.

Writes results/agents/{sarsa-5x4y-pomdp, sarsa-5x4y-filter, dqn-128-filter}.npz (+ .json
provenance). Each wraps a clean (noise-free) agent: the published results/agents/sarsa-5x4y.npz
and dqn-128.npz when they exist, else seed 0 of the study's clean populations. They carry the
paper's noise sd 0.05 and the filter's measured process variance.
"""

from __future__ import annotations

from pathlib import Path

from jaxlander.arguments import documented_parser, noise_sd

NOISE_SD = 0.05  # the paper's
BASES = {
    "sarsa": ("agents/sarsa-5x4y.npz", "uncertainty/train/sarsa-clean/agents/sarsa-5x4y-seed0.npz"),
    "dqn": ("agents/dqn-128.npz", "uncertainty/train/dqn-clean/agents/dqn-128-seed0.npz"),
}


def base_agent(results: Path, algorithm: str) -> Path | None:
    """The first clean agent file of `algorithm` that exists under `results`."""
    return next((results / p for p in BASES[algorithm] if (results / p).is_file()), None)


def belief_agents(results: Path, sd: float = NOISE_SD) -> dict[Path, tuple[object, Path]]:
    """{output path: (belief agent, the clean agent file it wraps)}."""
    from jaxlander.agents.belief_agents import filter_agent, pomdp_agent
    from jaxlander.agents.saved import load_agent

    made = {}
    if sarsa := base_agent(results, "sarsa"):
        agent = load_agent(sarsa)
        made[results / "agents/sarsa-5x4y-pomdp.npz"] = (pomdp_agent(agent, sd), sarsa)
        made[results / "agents/sarsa-5x4y-filter.npz"] = (filter_agent(agent, sd), sarsa)
    if dqn := base_agent(results, "dqn"):
        made[results / "agents/dqn-128-filter.npz"] = (filter_agent(load_agent(dqn), sd), dqn)
    return made


def main(argv=None) -> int:
    from jaxlander.agents.saved import save_agent_object
    from jaxlander.io import atomic_write_json
    from jaxlander.provenance import provenance

    p = documented_parser("python -m jaxlander.analysis.uncertainty.publish", __doc__)
    p.add_argument(
        "--results", type=Path, default=Path("results"), help="results folder (default results)"
    )
    p.add_argument(
        "--noise", type=noise_sd, default=NOISE_SD, help="assumed noise sd (default %(default)s)"
    )
    args = p.parse_args(argv)
    made = belief_agents(args.results, args.noise)
    if not made:
        looked_for = sorted(v[0] for v in BASES.values())
        p.exit(2, f"no clean agent found under {args.results} (looked for {looked_for})\n")
    for path, (agent, source) in made.items():
        save_agent_object(path, agent)
        atomic_write_json(
            path.with_suffix(".json"),
            provenance(kind=agent.kind, base_agent=str(source), meta=agent.meta()),
        )
        print(f"{path} <- {source}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
