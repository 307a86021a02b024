"""Headless GIFs of a saved agent's greedy episodes, the running return drawn on each frame."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from jaxlander.env.make import make_env
from jaxlander.env.seeding import eval_env_seeds
from jaxlander.io import atomic_write_bytes


def _annotate(frame: np.ndarray, text: str) -> np.ndarray:
    from PIL import Image, ImageDraw

    image = Image.fromarray(np.ascontiguousarray(frame[::2, ::2]))  # half size keeps GIFs small
    draw = ImageDraw.Draw(image)
    draw.rectangle((4, 4, 8 + 7 * len(text), 20), fill=(0, 0, 0))
    draw.text((7, 6), text, fill=(255, 255, 255))
    return np.asarray(image)


def episode_frames(agent, *, seed: int, episode: int, frame_skip: int = 2, **env_options):
    """Frames of one greedy episode (every `frame_skip`-th) and its return."""
    env = make_env(render_mode="rgb_array", **env_options)
    try:
        obs, _ = env.reset(seed=seed)
        if hasattr(agent, "reset"):
            agent.reset(None)
        frames, ret, t, done = [], 0.0, 0, False
        while not done:
            if t % frame_skip == 0:
                frames.append(
                    _annotate(env.render(), f"episode {episode}  step {t}  return {ret:7.1f}")
                )
            action = int(np.asarray(agent.act(obs[None].astype(np.float32)))[0])
            obs, reward, terminated, truncated, _ = env.step(action)
            ret, t, done = ret + float(reward), t + 1, terminated or truncated
        frames.append(
            _annotate(env.render(), f"episode {episode}  step {t}  return {ret:7.1f}  (end)")
        )
    finally:
        env.close()
    return frames, ret


def render_gif(
    agent,
    out,
    *,
    episodes: int = 1,
    seed: int = 0,
    fps: int = 25,
    frame_skip: int = 2,
    **env_options,
) -> list[float]:
    """Write a GIF of `episodes` greedy episodes on held-out seeds; returns their returns."""
    import imageio.v2 as imageio

    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes!r}")
    all_frames, returns = [], []
    for i, env_seed in enumerate(eval_env_seeds(seed, episodes)):
        frames, ret = episode_frames(
            agent, seed=env_seed, episode=i, frame_skip=frame_skip, **env_options
        )
        all_frames.extend(frames + [frames[-1]] * fps)  # hold the last frame a second
        returns.append(ret)
    buffer = io.BytesIO()
    imageio.mimsave(buffer, all_frames, format="GIF", duration=1000 / fps, loop=0)
    atomic_write_bytes(Path(out), buffer.getvalue())
    return returns
