"""Real-time factor of YumiInHand-v0 with the DMG expert against raw ``mj_step`` (one JSON report).

    MUJOCO_GL=egl python bench/bench_rtf.py [--objects stairs,two-posts,mug,box]
        [--tasks in-hand,regrasp] [--episodes 10] [--seed 1000] [--profile FILE]

Side by side in one process, on the same seeded episodes (episode ``i`` of a cell resets
with seed ``seed + i``; one env and one expert per cell, as ``dmg-gym rollouts`` runs
them), per (object, task) cell and in total:

- ``rtf_with_expert``: simulated seconds / wall seconds of the whole episodes (reset, the
  expert's ``predict`` and ``env.step``);
- ``rtf_env``: simulated seconds / wall seconds of reset and ``env.step`` alone (the
  expert's decision time left out);
- ``raw_rtf_in_loop``: simulated seconds / seconds spent inside ``mujoco.mj_step`` during
  those very steps (the same model, states and controls; every ``mj_step`` call is timed);
- ``raw_rtf_replay``: simulated seconds / seconds of ``mj_step`` alone, replayed after each
  episode from the state each ``env.step`` started in (the reset's settling: from the
  state it settled in), for as many physics steps as it took, in one
  ``mj_step(nstep=N)`` call with the controls held;
- ``env_of_raw`` = ``rtf_env / raw_rtf_replay`` and ``with_expert_of_raw`` likewise;
- per primitive type (``translation``, ``rotation``, ``regrasp``, and ``reset``): count,
  wall seconds, simulated seconds, seconds inside ``mj_step`` and its share of the wall;
- the expert's ``predict`` seconds: count, median, max; ``episodes_per_minute``;
- ``cpu``: the same rates on this process's CPU time (``time.process_time``) instead of
  the wall clock, for a machine shared with other work (``mj_step`` calls themselves are
  timed on the wall clock only: a CPU-time read costs microseconds).

``--profile FILE`` writes a ``cProfile`` of the episodes (env and expert construction
excluded) to FILE (``python -m pstats FILE``); the profiler slows the Python side, so
take the rates from a run without it.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planners.atomic import atomic_path

PRIMITIVES = ("translation", "rotation", "regrasp")
STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION


@dataclass
class Bucket:
    """Time spent in one kind of work."""

    count: int = 0
    wall_s: float = 0.0
    sim_s: float = 0.0
    mj_step_s: float = 0.0
    physics_steps: int = 0
    replay_s: float = 0.0
    cpu_s: float = 0.0
    replay_cpu_s: float = 0.0

    def add(self, other: Bucket) -> None:
        """Accumulate ``other`` into this bucket."""
        self.count += other.count
        self.wall_s += other.wall_s
        self.sim_s += other.sim_s
        self.mj_step_s += other.mj_step_s
        self.physics_steps += other.physics_steps
        self.replay_s += other.replay_s
        self.cpu_s += other.cpu_s
        self.replay_cpu_s += other.replay_cpu_s

    def report(self) -> dict[str, Any]:
        """JSON form with the derived rates."""
        return {
            "count": self.count,
            "wall_s": round(self.wall_s, 4),
            "sim_s": round(self.sim_s, 4),
            "mj_step_s": round(self.mj_step_s, 4),
            "mj_step_share": _ratio(self.mj_step_s, self.wall_s),
            "physics_steps": self.physics_steps,
            "rtf": _ratio(self.sim_s, self.wall_s),
            "raw_rtf_in_loop": _ratio(self.sim_s, self.mj_step_s),
            "raw_rtf_replay": _ratio(self.sim_s, self.replay_s),
            "cpu_s": round(self.cpu_s, 4),
            "rtf_cpu": _ratio(self.sim_s, self.cpu_s),
            "raw_rtf_replay_cpu": _ratio(self.sim_s, self.replay_cpu_s),
        }


def _ratio(a: float, b: float) -> float | None:
    return round(a / b, 4) if b > 0.0 else None


class StepTimer:
    """Replaces ``mujoco.mj_step`` by a timed call; time and steps go to :attr:`bucket`."""

    def __init__(self) -> None:
        self.inner: Callable[..., None] = mujoco.mj_step
        self.bucket: Bucket | None = None
        self.outside_s = 0.0  # mj_step time outside any bucket (should stay 0)

    def __call__(self, m: mujoco.MjModel, d: mujoco.MjData, nstep: int = 1) -> None:
        t0 = time.perf_counter()
        self.inner(m, d, nstep)
        dt = time.perf_counter() - t0
        b = self.bucket
        if b is None:
            self.outside_s += dt
        else:
            b.mj_step_s += dt
            b.physics_steps += nstep

    def install(self) -> None:
        """Every ``mujoco.mj_step(...)`` call from now on is timed."""
        mujoco.mj_step = self

    def uninstall(self) -> None:
        """Restore the plain ``mujoco.mj_step``."""
        mujoco.mj_step = self.inner


@dataclass
class Snapshot:
    """State a stretch of simulation started in, for the replay."""

    kind: str
    state: np.ndarray
    forcerange: np.ndarray
    steps: int = 0


@dataclass
class Cell:
    """Measurements of one (object, task) cell."""

    obj: str
    task: str
    buckets: dict[str, Bucket] = field(default_factory=dict)
    predict_s: list[float] = field(default_factory=list)
    predict_cpu_s: float = 0.0
    solved: int = 0
    episodes: int = 0
    episode_wall_s: float = 0.0
    timestep_s: float = 0.0
    control_period_s: float = 0.0

    def bucket(self, name: str) -> Bucket:
        """The bucket of ``name`` (created empty)."""
        return self.buckets.setdefault(name, Bucket())


def _snapshot(m: mujoco.MjModel, d: mujoco.MjData, kind: str) -> Snapshot:
    state = np.empty(mujoco.mj_stateSize(m, STATE_SPEC))
    mujoco.mj_getState(m, d, state, STATE_SPEC)
    return Snapshot(kind, state, m.actuator_forcerange.copy())


def _replay(m: mujoco.MjModel, snaps: list[Snapshot], cell: Cell, inner: Callable) -> None:
    """``mj_step`` alone from each snapshot for its step count, into the cell's buckets."""
    keep = m.actuator_forcerange.copy()
    work = mujoco.MjData(m)
    for s in snaps:
        if s.steps <= 0:
            continue
        mujoco.mj_setState(m, work, s.state, STATE_SPEC)
        m.actuator_forcerange[:] = s.forcerange
        mujoco.mj_forward(m, work)
        c0, t0 = time.process_time(), time.perf_counter()
        inner(m, work, s.steps)
        b = cell.bucket(s.kind)
        b.replay_s += time.perf_counter() - t0
        b.replay_cpu_s += time.process_time() - c0
    m.actuator_forcerange[:] = keep


def run_cell(obj: str, task: str, episodes: int, seed: int, timer: StepTimer, prof: Any) -> Cell:
    """Run the expert on ``episodes`` seeded episodes of one cell, timing every part."""
    import gymnasium as gym

    import dmg_gym  # noqa: F401  (registers the envs)
    from planners.expert.policy import RUNNING, DmgExpertPolicy

    env = gym.make("dmg_gym/YumiInHand-v0", object=obj, task=task)
    expert = DmgExpertPolicy(env)
    u = env.unwrapped
    m, d = u.model, u.data
    dt = float(m.opt.timestep)
    # one command per physics step unless the tracker says otherwise (its control period)
    period = float(getattr(u.ctl.tracker, "dt", dt))
    cell = Cell(obj, task, timestep_s=dt, control_period_s=period)
    for i in range(episodes):
        if prof is not None:
            prof.enable()
        t_ep = time.perf_counter()
        b = Bucket(1)
        timer.bucket = b
        c0, t0 = time.process_time(), time.perf_counter()
        obs, _ = env.reset(seed=seed + i)
        b.wall_s = time.perf_counter() - t0
        b.cpu_s = time.process_time() - c0
        timer.bucket = None
        b.sim_s = b.physics_steps * dt  # every settling try (data.time restarts per try)
        cell.bucket("reset").add(b)
        # the reset's settling is replayed from the settled state, for as many steps
        snaps = [_snapshot(m, d, "reset")]
        snaps[0].steps = b.physics_steps
        expert.reset()
        info: dict[str, Any] = {}
        while True:
            c0, t0 = time.process_time(), time.perf_counter()
            action, status = expert.predict(obs)
            cell.predict_s.append(time.perf_counter() - t0)
            cell.predict_cpu_s += time.process_time() - c0
            if int(status) != RUNNING:
                break
            kind = PRIMITIVES[int(np.asarray(action["type"]).reshape(-1)[0])]
            snap = _snapshot(m, d, kind)
            b = Bucket(1)
            timer.bucket = b
            sim0 = float(d.time)
            c0, t0 = time.process_time(), time.perf_counter()
            obs, _, term, trunc, info = env.step(action)
            b.wall_s = time.perf_counter() - t0
            b.cpu_s = time.process_time() - c0
            timer.bucket = None
            b.sim_s = float(d.time) - sim0
            snap.steps = b.physics_steps
            snaps.append(snap)
            cell.bucket(kind).add(b)
            if term or trunc:
                break
        cell.episode_wall_s += time.perf_counter() - t_ep
        if prof is not None:
            prof.disable()
        cell.episodes += 1
        cell.solved += int(bool(info.get("is_success", False)))
        print(
            f"{obj} {task} episode {i} (seed {seed + i}): "
            f"{time.perf_counter() - t_ep:.1f} s wall, {len(snaps) - 1} primitives",
            file=sys.stderr,
        )
        _replay(m, snaps, cell, timer.inner)
    env.close()
    return cell


def summary(cells: list[Cell]) -> dict[str, Any]:
    """The JSON report of ``cells`` together (one cell or all)."""
    total = Bucket()
    kinds: dict[str, Bucket] = {}
    predict: list[float] = []
    wall = predict_cpu = 0.0
    for c in cells:
        wall += c.episode_wall_s
        predict_cpu += c.predict_cpu_s
        predict += c.predict_s
        for k, b in c.buckets.items():
            total.add(b)
            kinds.setdefault(k, Bucket()).add(b)
    expert_s = sum(predict)
    rtf_env = _ratio(total.sim_s, total.wall_s)
    rtf_all = _ratio(total.sim_s, wall)
    raw = _ratio(total.sim_s, total.replay_s)
    rtf_env_cpu = _ratio(total.sim_s, total.cpu_s)
    rtf_all_cpu = _ratio(total.sim_s, total.cpu_s + predict_cpu)
    raw_cpu = _ratio(total.sim_s, total.replay_cpu_s)
    return {
        "episodes": sum(c.episodes for c in cells),
        "solved": sum(c.solved for c in cells),
        "sim_s": round(total.sim_s, 3),
        "wall_s": round(wall, 3),
        "env_wall_s": round(total.wall_s, 3),
        "expert_s": round(expert_s, 3),
        "rtf_with_expert": rtf_all,
        "rtf_env": rtf_env,
        "raw_rtf_in_loop": _ratio(total.sim_s, total.mj_step_s),
        "raw_rtf_replay": raw,
        "env_of_raw": _ratio(rtf_env or 0.0, raw or 0.0),
        "with_expert_of_raw": _ratio(rtf_all or 0.0, raw or 0.0),
        "mj_step_share_env": _ratio(total.mj_step_s, total.wall_s),
        "episodes_per_minute": _ratio(60.0 * sum(c.episodes for c in cells), wall),
        "cpu": {
            "env_cpu_s": round(total.cpu_s, 3),
            "expert_cpu_s": round(predict_cpu, 3),
            "rtf_with_expert": rtf_all_cpu,
            "rtf_env": rtf_env_cpu,
            "raw_rtf_replay": raw_cpu,
            "env_of_raw": _ratio(rtf_env_cpu or 0.0, raw_cpu or 0.0),
            "with_expert_of_raw": _ratio(rtf_all_cpu or 0.0, raw_cpu or 0.0),
            "episodes_per_minute": _ratio(
                60.0 * sum(c.episodes for c in cells), total.cpu_s + predict_cpu
            ),
        },
        "predict": {
            "count": len(predict),
            "median_s": round(statistics.median(predict), 4) if predict else None,
            "max_s": round(max(predict), 4) if predict else None,
            "total_s": round(expert_s, 3),
        },
        "by_type": {k: kinds[k].report() for k in ("reset", *PRIMITIVES) if k in kinds},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", default="stairs,two-posts,mug,box")
    ap.add_argument("--tasks", default="in-hand,regrasp")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1000)
    ap.add_argument("--profile", type=Path, default=None, help="write a cProfile here")
    a = ap.parse_args()
    if a.episodes < 1:
        print("error: --episodes must be >= 1", file=sys.stderr)
        sys.exit(2)
    if a.profile is not None and not a.profile.parent.is_dir():
        print(f"error: --profile folder {a.profile.parent} does not exist", file=sys.stderr)
        sys.exit(2)
    timer = StepTimer()
    timer.install()
    prof = cProfile.Profile() if a.profile is not None else None
    cells: list[Cell] = []
    try:
        for obj in a.objects.split(","):
            for task in a.tasks.split(","):
                cells.append(run_cell(obj, task, a.episodes, a.seed, timer, prof))
    finally:
        timer.uninstall()
    if prof is not None:
        with atomic_path(a.profile) as tmp:
            prof.dump_stats(str(tmp))
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False
    ).stdout.strip()
    report = {
        "bench": "rtf",
        "commit": commit,
        "seed": a.seed,
        "episodes_per_cell": a.episodes,
        "timestep_s": cells[0].timestep_s,
        "control_period_s": cells[0].control_period_s,
        "load_average": os.getloadavg(),
        "mj_step_outside_buckets_s": round(timer.outside_s, 4),
        "total": summary(cells),
        "cells": [{"object": c.obj, "task": c.task, **summary([c])} for c in cells],
    }
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
