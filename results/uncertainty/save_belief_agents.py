"""Write results/agents/{sarsa-5x4y-pomdp, sarsa-5x4y-filter, dqn-128-filter}.npz (+ .json provenance).

Each wraps a clean (noise-free) agent: the published results/agents/sarsa-5x4y.npz and
dqn-128.npz when they exist, else seed 0 of this study's clean populations
(results/uncertainty/train/{sarsa,dqn}-clean/agents/*-seed0.npz). They carry the paper's noise
sd 0.05 and the filter's measured process variance.
Usage: .venv/bin/python results/uncertainty/save_belief_agents.py
"""

from pathlib import Path

from jaxlander.agent_io import load_agent, save_agent_object
from jaxlander.belief_agents import filter_agent, pomdp_agent
from jaxlander.io import atomic_write_json
from jaxlander.provenance import provenance

SD = 0.05
BASES = {
    "sarsa": ("results/agents/sarsa-5x4y.npz", "results/uncertainty/train/sarsa-clean/agents/sarsa-5x4y-seed0.npz"),
    "dqn": ("results/agents/dqn-128.npz", "results/uncertainty/train/dqn-clean/agents/dqn-128-seed0.npz"),
}


def base(algorithm):
    for p in BASES[algorithm]:
        if Path(p).is_file():
            return p
    return None


def main():
    made = {}
    sarsa = base("sarsa")
    if sarsa:
        agent = load_agent(sarsa)
        made["results/agents/sarsa-5x4y-pomdp.npz"] = (pomdp_agent(agent, SD), sarsa)
        made["results/agents/sarsa-5x4y-filter.npz"] = (filter_agent(agent, SD), sarsa)
    dqn = base("dqn")
    if dqn:
        made["results/agents/dqn-128-filter.npz"] = (filter_agent(load_agent(dqn), SD), dqn)
    for path, (agent, source) in made.items():
        save_agent_object(path, agent)
        atomic_write_json(Path(path).with_suffix(".json"), provenance(
            kind=agent.kind, base_agent=source, meta=agent.meta()))
        print(f"{path} <- {source}")


if __name__ == "__main__":
    main()
