"""python -m jaxlander.bench soak [sweep] [sarsa] [dqn]: SIGKILL a run at seeded random moments,
resume it each time, and compare what it finally wrote with an uninterrupted run's.

  sweep  a quick sweep (a built-in grid of six small cells, or --sweep FILE), 2 pool workers:
         after a kill, the same command again (a sweep resumes by itself)
  sarsa  `train sarsa --checkpoint-every 1ep`: after a kill, --resume (the same command again
         when no checkpoint was written yet)
  dqn    `train dqn --checkpoint-every 1ep`, the same way

Each kind runs once uninterrupted (its wall time T), then killed runs: SIGKILL (the whole
process group) at a moment uniform in (0, T), T following the latest run that ended unkilled
(the machine's load changes); or, for a share --at-commit of the kills, the moment the process
begins its second commit (a cell's temporary folder, a checkpoint's temporary file appears;
the first is let through so that every run gets further). A kill "landed during a commit"
when it left such a temporary behind. A killed run that finishes is compared with the
uninterrupted one, and a new one starts until --kills kills have landed. Compared \
(bench/compare.py): every file, hidden ones too (a leftover is a
difference), with what differs between any two runs (timings, when, where) left out; .npz
arrays bit for bit. The runs' own lines count the cells or checkpoints they found damaged
(there should be none: a kill never damages). Prints one line per kind; --out writes
soak.json with provenance.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from jaxlander.arguments import documented_parser, positive_int, probability, seed_int
from jaxlander.bench.compare import compare
from jaxlander.bench.soak_targets import (
    BUILTIN_SWEEP,
    DQN,
    KINDS,
    SARSA,
    Target,
    sweep_target,
    train_target,
)


@dataclass
class Soak:
    """The figures of one kind's soak."""

    kind: str
    kills: int = 0
    aimed_at_commits: int = 0  # kills that waited for a commit to begin
    during_commit: int = 0  # kills that left a commit's temporary behind
    found_damaged: int = 0  # lines of the runs saying a cell or checkpoint was damaged
    starts: int = 0
    runs_compared: int = 0  # killed runs resumed to the end and compared
    files_compared: int = 0  # in those
    never_killed: int = 0  # runs that finished before their kill moment (compared too)
    differences: list[str] = field(default_factory=list)
    clean_wall_s: float = 0.0
    wall_s: float = 0.0


def _start(target: Target, out: Path, log: Path) -> subprocess.Popen:
    with open(log, "ab") as f:
        return subprocess.Popen(
            target.argv(out), stdout=f, stderr=subprocess.STDOUT, start_new_session=True
        )


def _watch(proc, target: Target, out: Path, until: float, at_commit: int | None) -> str:
    """Wait until PROC exits ('exited'), the clock reaches UNTIL ('time') or, with AT_COMMIT=k,
    the k-th commit of this process begins ('commit')."""
    seen: set[str] = set()
    while proc.poll() is None:
        if at_commit is not None:
            try:
                seen.update(
                    n for n in os.listdir(target.commit_dir(out)) if target.begins_commit(n)
                )
            except FileNotFoundError:
                pass
            if len(seen) >= at_commit:
                return "commit"
        if time.monotonic() >= until:
            return "time"
        time.sleep(0.0005 if at_commit is not None else 0.01)
    return "exited"


def _kill(proc) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()


class _Soaker:
    def __init__(self, target: Target, workdir: Path, log):
        self.target, self.workdir, self.log = target, workdir, log
        self.logs = workdir / "logs"
        self.logs.mkdir(parents=True, exist_ok=True)
        self.clean = workdir / f"{target.name}-clean"
        self.report = Soak(target.name)

    def run_clean(self) -> float:
        start = time.monotonic()
        proc = _start(self.target, self.clean, self.logs / f"{self.clean.name}.log")
        if proc.wait() != 0:
            raise RuntimeError(
                f"the uninterrupted {self.target.name} run exited {proc.returncode}; "
                f"see {self.logs}"
            )
        self.report.clean_wall_s = time.monotonic() - start
        return self.report.clean_wall_s

    def kill_once(self, out: Path, wait_s: float, at_commit: int | None) -> tuple[bool, int, float]:
        """Start (or resume) the run in OUT and kill it: (killed, exit code, seconds it ran)."""
        r = self.report
        r.starts += 1
        before = self.leftovers(
            out
        )  # an earlier kill's, if this start is killed before it cleans them
        start = time.monotonic()
        proc = _start(self.target, out, self.logs / f"{out.name}.log")
        if _watch(proc, self.target, out, start + wait_s, at_commit) == "exited":
            return False, proc.returncode, time.monotonic() - start
        _kill(proc)
        r.kills += 1
        r.aimed_at_commits += at_commit is not None
        r.during_commit += bool(self.leftovers(out) - before)
        return True, -signal.SIGKILL, time.monotonic() - start

    def leftovers(self, out: Path) -> set[str]:
        try:
            return {n for n in os.listdir(self.target.commit_dir(out)) if self.target.leftover(n)}
        except FileNotFoundError:
            return set()

    def finish(self, out: Path) -> None:
        self.report.starts += 1
        proc = _start(self.target, out, self.logs / f"{out.name}.log")
        self.finished(out, proc.wait(), killed=True)

    def finished(self, out: Path, code: int, killed: bool) -> None:
        """Count the damage the runs in OUT reported and compare what they wrote."""
        r = self.report
        text = (self.logs / f"{out.name}.log").read_text(errors="replace")
        r.found_damaged += sum(text.count(mark) for mark in self.target.damaged_marks)
        if code != 0:
            r.differences.append(
                f"{out.name}: a run exited {code}: {text.strip().splitlines()[-1:]}"
            )
            return
        diffs, n = compare(self.clean, out)
        r.differences += [f"{out.name}: {d}" for d in diffs]
        if not killed:
            r.never_killed += 1
            return
        r.runs_compared += 1
        r.files_compared += n
        self.log(
            f"soak {r.kind}: {out.name} resumed to the end ({r.kills} kills so far): "
            f"{len(diffs)} differences in {n} files"
        )


def soak(
    target: Target, workdir: Path, *, kills: int, seed: int, at_commit: float, log=print
) -> Soak:
    """Run TARGET once uninterrupted, then kill and resume runs until KILLS kills have landed;
    each killed run is resumed to the end and compared with the uninterrupted one. A random kill
    falls in (0, T), T the length of the latest run that finished unkilled from the start (the
    machine's load changes)."""
    rng = np.random.default_rng(
        [seed, KINDS.index(target.name) if target.name in KINDS else len(KINDS)]
    )
    s = _Soaker(target, workdir, log)
    t0 = time.monotonic()
    horizon = s.run_clean()
    run, kills_here = 0, 0  # kills_here: kills of the run in folder `run`, not finished yet
    while s.report.kills < kills and not s.report.differences:
        if s.report.starts > 20 * kills + 20:
            s.report.differences.append(f"gave up after {s.report.starts} starts")
            break
        aim = bool(rng.random() < at_commit)
        wait_s = 3 * horizon if aim else float(rng.uniform(0, horizon))
        out = workdir / f"{target.name}-killed-{run}"
        killed, code, ran_s = s.kill_once(out, wait_s, 2 if aim else None)
        if killed:
            kills_here += 1
            continue
        if kills_here == 0:
            horizon = ran_s
        s.finished(out, code, killed=kills_here > 0)
        run, kills_here = run + 1, 0
    if kills_here and not s.report.differences:
        s.finish(workdir / f"{target.name}-killed-{run}")
    s.report.wall_s = time.monotonic() - t0
    return s.report


# --- the command ----------------------------------------------------------------------------


def _kind(text: str) -> str:
    if text not in KINDS:
        raise argparse.ArgumentTypeError(f"{text!r} is not one of {', '.join(KINDS)}")
    return text


def build_parser() -> argparse.ArgumentParser:
    p = documented_parser("python -m jaxlander.bench soak", __doc__)
    p.add_argument(
        "kinds",
        nargs="*",
        type=_kind,
        default=[],
        metavar="KIND",
        help="sweep, sarsa and/or dqn (default all three)",
    )
    p.add_argument("--kills", type=positive_int, default=30, help="kills of the sweep (default 30)")
    p.add_argument(
        "--train-kills", type=positive_int, default=10, help="kills per training run (default 10)"
    )
    p.add_argument("--seed", type=seed_int, default=0, help="seeds the kill moments (default 0)")
    p.add_argument(
        "--at-commit",
        type=probability,
        default=0.3,
        help="share of the kills that wait for a commit to begin (default 0.3)",
    )
    p.add_argument(
        "--sweep",
        type=Path,
        default=None,
        help="a sweep file (default: a built-in grid of six cells)",
    )
    p.add_argument("--workers", type=positive_int, default=2, help="sweep workers (default 2)")
    p.add_argument(
        "--workdir",
        type=Path,
        default=None,
        help="where the runs write (default: a temporary folder)",
    )
    p.add_argument(
        "--keep", action="store_true", help="keep the runs' folders (kept anyway on a difference)"
    )
    p.add_argument("--out", default=None, help="write soak.json (+ provenance) here")
    return p


def summary_line(r: Soak, load: tuple[float, float]) -> str:
    return (
        f"soak {r.kind}: {r.kills} kills ({r.aimed_at_commits} aimed at a commit), "
        f"{r.during_commit} landed during a commit; {r.found_damaged} damaged cells or checkpoints "
        f"found after them; {r.runs_compared} killed runs resumed to the end, {r.files_compared} "
        f"files compared with the uninterrupted run's (and {r.never_killed} runs that ended before "
        f"their kill): {len(r.differences)} differences; {r.starts} starts in {r.wall_s:.0f} s "
        f"(uninterrupted {r.clean_wall_s:.1f} s); load average {load[0]:.1f} -> {load[1]:.1f} on "
        f"{os.cpu_count()} CPUs"
    )


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    args.kinds = args.kinds or list(KINDS)
    workdir = Path(args.workdir or tempfile.mkdtemp(prefix="jaxlander-soak-"))
    workdir.mkdir(parents=True, exist_ok=True)
    sweep_file = args.sweep
    if sweep_file is None:
        sweep_file = workdir / "soak.toml"
        sweep_file.write_text(BUILTIN_SWEEP)
    targets = {
        "sweep": lambda: sweep_target(sweep_file.resolve(), args.workers),
        "sarsa": lambda: train_target("sarsa", SARSA, "1ep"),
        "dqn": lambda: train_target("dqn", DQN, "1ep"),
    }
    t0, reports, lines = time.perf_counter(), [], []
    for kind in dict.fromkeys(args.kinds):
        load = os.getloadavg()[0]
        r = soak(
            targets[kind](),
            workdir,
            kills=args.kills if kind == "sweep" else args.train_kills,
            seed=args.seed,
            at_commit=args.at_commit,
            log=lambda m: print(m, file=sys.stderr, flush=True),
        )
        lines.append(summary_line(r, (load, os.getloadavg()[0])))
        print(lines[-1], flush=True)
        for d in r.differences:
            print(f"  {d}", flush=True)
        reports.append(asdict(r))
    failed = any(r["differences"] or r["found_damaged"] for r in reports)
    if args.out:
        from jaxlander.io import atomic_write_json
        from jaxlander.provenance import provenance

        atomic_write_json(
            f"{args.out}/soak.json",
            {
                "kinds": list(args.kinds),
                "seed": args.seed,
                "at_commit": args.at_commit,
                "lines": lines,
                "reports": reports,
                "provenance": provenance(wall_time_s=round(time.perf_counter() - t0, 2)),
            },
        )
        print(json.dumps({"wrote": f"{args.out}/soak.json"}))
    if failed or args.keep:
        print(f"runs kept in {workdir}", file=sys.stderr)
    else:
        shutil.rmtree(workdir, ignore_errors=True)
    return 1 if failed else 0
