"""The tiny real sweep the sweep tests share: Sarsa (1x1y) and the random agent, 4 episodes each,
clean and under engine failure 0.2, 4 greedy evaluation episodes. Each test file adds its figures."""

from pathlib import Path

TINY_GRID = """
[base]
sarsa.episodes = 4
random.episodes = 4
random.num_envs = 2
eval.episodes = 4
eval.num_envs = 2
[grid]
agent = [{ label = "sarsa", algorithm = "sarsa", sarsa.scheme = "1x1y" }, { label = "random", algorithm = "random" }]
"env.failure" = [0.0, 0.2]
"""


def write(tmp_path: Path, text: str, name: str = "tiny.toml") -> Path:
    """`text` as the sweep file tmp_path/name."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    path = tmp_path / name
    path.write_text(text)
    return path
