"""The two-process backends: sub-envs split over this process and one worker process.

`lean_mp` splits lean sub-envs, `gymnasium_mp` gymnasium's own (SyncVectorEnv over make_env's
stack). This process steps the first ceil(N/2) sub-envs while a worker (`python -m
jaxlander.env.backends.env_worker`, a plain subprocess) steps the rest on the other core. Arrays
travel through a shared memory-mapped file; the pipes carry one command byte each way, so
nothing is pickled. Each sub-env is seeded and stepped exactly as in the one-process backend, so
results equal lean's and gymnasium's for the same seeds and actions.
"""

from __future__ import annotations

import json
import os
import select
import subprocess
import sys
import tempfile
import time

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

from jaxlander.env.backends.lean import LeanLunarLanderVec
from jaxlander.env.mixture import CONDITION_INFO_KEYS

HALF_KINDS = ("lean", "gymnasium")  # what each process steps; the backend is KIND + "_mp"


def half_env(kind: str, num_envs: int, options) -> gym.vector.VectorEnv:
    """One process's share of the sub-envs: a lean vector env or gymnasium's SyncVectorEnv."""
    if kind == "lean":
        return LeanLunarLanderVec(num_envs, options)
    if kind == "gymnasium":
        from jaxlander.env.gymnasium_env import gymnasium_vec_env

        return gymnasium_vec_env(num_envs, options)
    raise ValueError(f"kind must be one of {HALF_KINDS}, got {kind!r}")


def applied_forces(info: dict, num_envs: int) -> np.ndarray:
    """info["applied_force"] as an (N, 2) float array, zeros where no force was applied.

    lean gives that array; gymnasium's SyncVectorEnv gives an object array of tuples (0 where a
    sub-env did not step)."""
    value = info.get("applied_force")
    if value is None:
        return np.zeros((num_envs, 2))
    if value.dtype == object:
        return np.array(
            [v if isinstance(v, tuple) else (0.0, 0.0) for v in value.tolist()], dtype=float
        )
    return value


SPIN_S = (
    0.001  # poll a reply this long before sleeping in the kernel (a sleeping vCPU wakes slowly)
)


def read_byte(fd: int, spin_s: float = SPIN_S) -> bytes:
    """One byte from the non-blocking pipe `fd` (b"" at EOF): poll up to spin_s, then block."""
    deadline = None
    while True:
        try:
            return os.read(fd, 1)
        except BlockingIOError:
            pass
        now = time.perf_counter()
        if deadline is None:
            deadline = now + spin_s
        elif now > deadline:
            select.select([fd], [], [])


def _fields(n: int) -> list[tuple[str, str, tuple]]:
    """The shared file's arrays for n sub-envs, in file order: (name, dtype, shape)."""
    one = (n,)  # one value per sub-env
    # fmt: off
    return [
        # to the worker: the actions, and the seeds of the resets that come with them
        ("actions", "i8", one), ("seeds", "i8", one), ("seeded", "u1", one),
        # back: the step
        ("obs", "f4", (n, 8)), ("reward", "f8", one),
        ("terminated", "u1", one), ("truncated", "u1", one),
        # back: the wrappers' info (the action executed, a failed engine, the force applied,
        # and which sub-envs the wrappers stepped)
        ("executed", "i8", one), ("failed", "u1", one),
        ("applied", "f8", (n, 2)), ("stepped", "u1", one),
        # back: the episode's condition under a mixture (the force as its index in force_names)
        ("cond_noise", "f8", one), ("cond_failure", "f8", one), ("cond_force", "i8", one),
    ]
    # fmt: on


def shared_arrays(path: str, n: int, create: bool) -> dict[str, np.ndarray]:
    """Views of the shared file laid out as _fields(n); `create` sizes the file first."""
    fields = _fields(n)
    size = sum(np.dtype(d).itemsize * int(np.prod(s)) for _, d, s in fields)
    if create:
        with open(path, "wb") as f:
            f.truncate(size)
    mm = np.memmap(path, dtype=np.uint8, mode="r+", shape=(size,))
    out, offset = {}, 0
    for name, dtype, shape in fields:
        nbytes = np.dtype(dtype).itemsize * int(np.prod(shape))
        out[name] = mm[offset : offset + nbytes].view(dtype).reshape(shape)
        offset += nbytes
    return out


def options_to_json(options) -> str:
    force = options.force
    return json.dumps(
        {
            "noise": list(options.noise),
            "failure": options.failure,
            "gym_kwargs": options.gym_kwargs,
            "force": None
            if force is None
            else {"mean": list(force.mean), "sd": list(force.sd), "name": force.name},
            "mixture": None if options.mixture is None else options.mixture.to_list(),
        }
    )


def options_from_json(text: str):
    from jaxlander.env.forces import ForceSpec
    from jaxlander.env.options import EnvOptions

    d = json.loads(text)
    force = d["force"] and ForceSpec(
        mean=tuple(d["force"]["mean"]), sd=tuple(d["force"]["sd"]), name=d["force"]["name"]
    )
    return EnvOptions.build(
        noise=d["noise"],
        failure=d["failure"],
        force=force,
        mixture=d.get("mixture"),
        **d["gym_kwargs"],
    )


def write_conditions(sh: dict, info: dict, force_names: tuple[str, ...]) -> None:
    """A half env's episode conditions (its info under a mixture) into the shared file; the
    force as its index in the mixture's force_names."""
    sh["cond_noise"][:] = info["condition_noise"]
    sh["cond_failure"][:] = info["condition_failure"]
    sh["cond_force"][:] = [force_names.index(f) for f in info["condition_force"].tolist()]


def read_conditions(here: dict, sh: dict, force_names: tuple[str, ...]) -> dict:
    """The conditions of both halves as one info dict (every sub-env has one: masks all true)."""
    far_force = np.array([force_names[i] for i in sh["cond_force"].tolist()], dtype=object)
    out = {}
    for key, far in zip(
        CONDITION_INFO_KEYS, (sh["cond_noise"].copy(), sh["cond_failure"].copy(), far_force)
    ):
        out[key] = np.concatenate([np.asarray(here[key], dtype=far.dtype), far])
        out["_" + key] = np.ones(len(out[key]), dtype=bool)
    return out


def _worker_environ() -> dict[str, str]:
    """This environment, with jaxlander importable in the worker even when not installed."""
    root = os.path.dirname(
        os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    )
    path = os.environ.get("PYTHONPATH")
    return dict(os.environ, PYTHONPATH=root if not path else root + os.pathsep + path)


class TwoProcessVec(gym.vector.VectorEnv):
    """N sub-envs of `kind`: the first `local` here, the rest in a worker process, stepped
    concurrently."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, options, kind: str = "lean"):
        self.num_envs = num_envs
        self.options = options
        self.backend_name = kind + "_mp"
        self.local = (num_envs + 1) // 2
        self.remote = num_envs - self.local
        self._here = half_env(kind, self.local, options)
        for attr in ("single_observation_space", "single_action_space"):
            setattr(self, attr, getattr(self._here, attr))
        self.observation_space = gym.vector.utils.batch_space(
            self.single_observation_space, num_envs
        )
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, num_envs)
        self.render_mode = None
        shm_dir = "/dev/shm" if os.path.isdir("/dev/shm") else None
        fd, self._path = tempfile.mkstemp(prefix="jaxlander-env-", dir=shm_dir)
        os.close(fd)
        self._shared = shared_arrays(self._path, self.remote, create=True)
        self._proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "jaxlander.env.backends.env_worker",
                self._path,
                str(self.remote),
                kind,
                options_to_json(options),
            ],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            bufsize=0,
            env=_worker_environ(),
        )
        self._reply_fd = self._proc.stdout.fileno()
        os.set_blocking(self._reply_fd, False)
        self._command(b"h")  # wait until the worker is ready

    def _send(self, cmd: bytes) -> None:
        self._proc.stdin.write(cmd)

    def _wait(self) -> None:
        reply = read_byte(self._reply_fd)
        if reply != b"k":
            raise RuntimeError(f"env worker failed (reply {reply!r}); its traceback is on stderr")

    def _command(self, cmd: bytes) -> None:
        self._send(cmd)
        self._wait()

    def reset(self, *, seed=None, options=None):
        n = self.num_envs
        seeds = (
            [None] * n
            if seed is None
            else [seed + i for i in range(n)]
            if isinstance(seed, int)
            else list(seed)
        )
        if len(seeds) != n:
            raise ValueError(
                f"seed must be None, an int or a list of {n} seeds, got {len(seeds)} seeds"
            )
        far = seeds[self.local :]
        self._shared["seeded"][:] = [s is not None for s in far]
        self._shared["seeds"][:] = [0 if s is None else s for s in far]
        self._send(b"r")
        obs_here, info_here = self._here.reset(seed=seeds[: self.local])
        self._wait()
        info = (
            {}
            if self.options.mixture is None
            else read_conditions(info_here, self._shared, self.options.mixture.force_names)
        )
        return np.concatenate([obs_here, self._shared["obs"]]), info

    def step(self, actions):
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs,):
            raise ValueError(f"actions must be {self.num_envs} integers in 0..3, got {actions!r}")
        self._shared["actions"][:] = actions[self.local :]
        self._send(b"s")
        obs, reward, terminated, truncated, info = self._here.step(actions[: self.local])
        self._wait()
        sh = self._shared
        info = self._merge_info(info, sh)
        return (
            np.concatenate([obs, sh["obs"]]),
            np.concatenate([reward, sh["reward"]]),
            np.concatenate([terminated, sh["terminated"].astype(bool)]),
            np.concatenate([truncated, sh["truncated"].astype(bool)]),
            info,
        )

    def _merge_info(self, here: dict, sh: dict) -> dict:
        stepped_far = sh["stepped"].astype(bool)
        out = {}
        pairs = []
        if self.options.may_fail:
            pairs += [
                ("executed_action", sh["executed"]),
                ("engine_failed", sh["failed"].astype(bool)),
            ]
        if self.options.may_force:
            pairs += [("applied_force", sh["applied"])]
        for key, far in pairs:
            if key not in here and not stepped_far.any():
                continue
            if key in here:
                mine = applied_forces(here, self.local) if key == "applied_force" else here[key]
                mask = here["_" + key]
            else:
                mine = np.zeros((self.local, *far.shape[1:]), dtype=far.dtype)
                mask = np.zeros(self.local, dtype=bool)
            out[key] = np.concatenate([mine, far])  # the worker wrote zeros where it did not step
            out["_" + key] = np.concatenate([mask, stepped_far])
        if self.options.mixture is not None:
            out.update(read_conditions(here, sh, self.options.mixture.force_names))
        return out

    def close(self, **kwargs):
        if getattr(self, "_proc", None) is not None:
            try:
                self._proc.stdin.write(b"q")
                self._proc.stdin.close()
                self._proc.wait(timeout=5)
            except (OSError, subprocess.TimeoutExpired):
                self._proc.kill()
            self._proc = None
            os.unlink(self._path)
        self._here.close()
        self.closed = True

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass
