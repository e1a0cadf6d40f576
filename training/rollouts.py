"""Expert rollouts of YumiInHand-v0 on local processes or Ray, recorded as a Minari dataset."""

from __future__ import annotations

import collections
import functools
import math
import multiprocessing as mp
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from dmg_gym.envs.common.cameras import OBS_MODES
from planners.errors import InvalidParameterError, MissingDependencyError
from planners.mesh.io import UNITS_M
from training.rollout_episode import FAILURE_CLASSES, EpisodeRecord, run_episode

TASKS = ("in-hand", "regrasp", "any")
#: Who pushes (the env's ``pusher``).
PUSHERS = ("arm", "support")


@dataclass(frozen=True)
class RolloutConfig:
    """What to roll out: episode ``i`` resets with seed ``seed + i``.

    Attributes:
        env_id: Gymnasium id (``dmg_gym/YumiInHand-v0``).
        object: Built-in object name or mesh path (in ``units``).
        task: Task family, one of :data:`TASKS`.
        episodes: Number of episodes.
        seed: Seed of episode 0.
        push_policy: ``model.zip`` of a learned push run instead of the scripted push
            (the env's ``push_policy`` kwarg), or ``None``.
        lookahead: The expert judges its steps by dry runs of its next decisions
            (``DmgExpertPolicy(lookahead=...)``; ``False``: it sends its first executable
            choice without dry runs).
        units: Length unit of a mesh file's coordinates (m, cm, mm; the env's
            ``object_units``); built-in objects ignore it.
        drags: The env makes what no push can as drags (the env's ``drags``); ``False``
            keeps to pushes.
        obs_mode: The env's ``obs_mode``: ``"state"``, or ``"rgb"`` / ``"rgbd"`` to record
            the camera images too (:mod:`dmg_gym.envs.common.cameras`).
        pusher: Who pushes (the env's ``pusher``): the second arm (``"arm"``) or the
            fixed support (``"support"``, in-hand tasks only).
    """

    env_id: str = "dmg_gym/YumiInHand-v0"
    object: str = "stairs"
    task: str = "any"
    episodes: int = 10
    seed: int = 0
    push_policy: str | None = None
    lookahead: bool = True
    units: str = "m"
    drags: bool = True
    obs_mode: str = "state"
    pusher: str = "arm"

    def __post_init__(self) -> None:
        if self.obs_mode not in OBS_MODES:
            raise InvalidParameterError(
                f"--obs-mode must be one of {', '.join(OBS_MODES)}, got {self.obs_mode!r}"
            )
        if self.pusher not in PUSHERS:
            raise InvalidParameterError(
                f"--pusher must be one of {', '.join(PUSHERS)}, got {self.pusher!r}"
            )
        if self.pusher == "support" and self.task != "in-hand":
            raise InvalidParameterError(
                f"--pusher support makes in-hand primitives only (no regrasps), so --task "
                f"{self.task} cannot be rolled out; pass --task in-hand"
            )
        if not isinstance(self.drags, bool):
            raise InvalidParameterError(f"drags must be True or False, got {self.drags!r}")
        if self.units not in UNITS_M:
            raise InvalidParameterError(
                f"--units must be one of {', '.join(UNITS_M)}, got {self.units!r}"
            )
        if self.task not in TASKS:
            raise InvalidParameterError(f"--task must be one of {TASKS}, got {self.task!r}")
        if self.episodes < 1:
            raise InvalidParameterError(f"--episodes must be >= 1, got {self.episodes}")
        if not isinstance(self.lookahead, bool):
            raise InvalidParameterError(f"lookahead must be True or False, got {self.lookahead!r}")
        if self.push_policy is not None and not Path(self.push_policy).is_file():
            raise InvalidParameterError(
                f"--push-policy {self.push_policy!r} does not exist; pass a model.zip "
                "written by `dmg-gym train`"
            )

    def to_dict(self) -> dict[str, Any]:
        """JSON form.

        ``push_policy`` only when set, ``lookahead`` only when off, ``units`` only when
        not metres and ``obs_mode`` only when not ``"state"``, so that older scratch
        folders still match.
        """
        out = asdict(self)
        if out["push_policy"] is None:
            del out["push_policy"]
        if out["lookahead"]:
            del out["lookahead"]
        if out["units"] == "m":
            del out["units"]
        if out["drags"]:
            del out["drags"]
        if out["obs_mode"] == "state":
            del out["obs_mode"]
        if out["pusher"] == "arm":
            del out["pusher"]
        return out

    def env_kwargs(self) -> dict[str, Any]:
        """``gym.make`` kwargs besides the id."""
        out: dict[str, Any] = {"object": self.object, "task": self.task}
        if self.units != "m":
            out["object_units"] = self.units
        if not self.drags:
            out["drags"] = False
        if self.push_policy is not None:
            out["push_policy"] = self.push_policy
        if self.obs_mode != "state":
            out["obs_mode"] = self.obs_mode
        if self.pusher != "arm":
            out["pusher"] = self.pusher
        return out


@functools.lru_cache(maxsize=2)
def _env_and_expert(
    env_id: str,
    obj: str,
    task: str,
    push_policy: str | None = None,
    lookahead: bool = True,
    units: str = "m",
    drags: bool = True,
    obs_mode: str = "state",
    pusher: str = "arm",
) -> tuple[Any, Any]:
    """One env and expert per (process, config), reused across that process's episodes."""
    import gymnasium as gym

    import dmg_gym  # noqa: F401  (registers the envs)
    from planners.expert.policy import DmgExpertPolicy

    extra: dict[str, Any] = {} if push_policy is None else {"push_policy": push_policy}
    if units != "m":
        extra["object_units"] = units
    if not drags:
        extra["drags"] = False
    if obs_mode != "state":
        extra["obs_mode"] = obs_mode
    if pusher != "arm":
        extra["pusher"] = pusher
    env = gym.make(env_id, object=obj, task=task, **extra)
    return env, DmgExpertPolicy(env, lookahead=lookahead)


def run_one(config: RolloutConfig, index: int) -> EpisodeRecord:
    """Run episode ``index`` of ``config`` in this process."""
    env, expert = _env_and_expert(
        config.env_id,
        config.object,
        config.task,
        config.push_policy,
        config.lookahead,
        config.units,
        config.drags,
        config.obs_mode,
        config.pusher,
    )
    try:
        return run_episode(env, expert, index, config.seed + index)
    except RuntimeError as exc:  # the env cannot set up a task of this family
        raise InvalidParameterError(
            f"episode {index} (seed {config.seed + index}): the env could not set up a "
            f"{config.task!r} task on {config.object!r} ({exc}); choose another --task"
        ) from exc


def _run_star(args: tuple[RolloutConfig, int]) -> EpisodeRecord:
    return run_one(*args)


def _local(config: RolloutConfig, todo: list[int], workers: int) -> Iterator[EpisodeRecord]:
    if workers <= 1:
        for i in todo:
            yield run_one(config, i)
        return
    ctx = mp.get_context("spawn")
    with ctx.Pool(min(workers, len(todo))) as pool:
        yield from pool.imap_unordered(_run_star, [(config, i) for i in todo])


def _require_ray() -> Any:
    try:
        import ray
    except ImportError as exc:
        raise MissingDependencyError(
            f"--ray-address needs Ray ({exc}); pip install 'dmg-gym[distributed]'"
        ) from exc
    return ray


def _ray(config: RolloutConfig, todo: list[int], address: str) -> Iterator[EpisodeRecord]:
    ray = _require_ray()
    started = not ray.is_initialized()
    if started:
        if address == "local":
            ray.init(include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    try:
        remote = ray.remote(num_cpus=1)(run_one)
        pending = [remote.remote(config, i) for i in todo]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            yield ray.get(ready[0])
    finally:
        if started:
            ray.shutdown()


def collect(
    config: RolloutConfig,
    *,
    workers: int = 1,
    ray_address: str | None = None,
    done: dict[int, EpisodeRecord] | None = None,
    on_episode: Callable[[EpisodeRecord], None] | None = None,
    progress: bool = False,
) -> list[EpisodeRecord]:
    """Run the expert over every episode of ``config``; records in episode order.

    Args:
        config: The rollout.
        workers: Local processes (``spawn``); 1 runs in this process.
        ray_address: Run on Ray instead: ``"local"`` (start a local instance), ``"auto"``
            or a cluster address. An already initialised Ray is used as it is.
        done: Episodes already recorded (``--resume``), by index; not rerun.
        on_episode: Called with each new record as it arrives (e.g. to save it).
        progress: Show a tqdm progress bar (stderr).

    Returns:
        One record per episode, sorted by index: the same for any worker count or backend
        (episode ``i`` always resets with seed ``seed + i`` in a fresh episode).
    """
    if workers < 1:
        raise InvalidParameterError(f"--workers must be >= 1, got {workers}")
    out = dict(done or {})
    todo = [i for i in range(config.episodes) if i not in out]
    if todo:
        it: Iterable[EpisodeRecord] = (
            _ray(config, todo, ray_address) if ray_address else _local(config, todo, workers)
        )
        if progress:
            from tqdm import tqdm

            it = tqdm(it, total=len(todo), desc="rollouts", unit="ep", dynamic_ncols=True)
        for rec in it:
            out[rec.index] = rec
            if on_episode is not None:
                on_episode(rec)
    return [out[i] for i in range(config.episodes)]


def _mean(xs: list[float]) -> float | None:
    return float(sum(xs) / len(xs)) if xs else None


def summarize(records: list[EpisodeRecord], seconds: float) -> dict[str, Any]:
    """The JSON report of a rollout (success rate, errors, failures by class).

    ``success_rate`` is solved / episodes (the env's ``is_success`` at the end) and
    ``feasible_success_rate`` is ``solved_feasible`` / the episodes the planner did not
    declare infeasible: an episode declared infeasible is not counted as solved there,
    even if its start already lies within the env's success tolerance (5 mm / 10 deg,
    looser than the expert's 3 mm / 5 deg). Final errors are means over the feasible
    episodes that ended with the object held (a dropped object has no grasp to measure).
    """
    s = [r.summary for r in records]
    n = len(s)
    solved = sum(bool(x["success"]) for x in s)
    infeasible = sum(bool(x["infeasible"]) for x in s)
    solved_feasible = sum(bool(x["success"]) and not x["infeasible"] for x in s)
    measured = [x for x in s if not x["infeasible"] and x["held"]]
    failures = {c: [x["index"] for x in s if x["failure"] == c] for c in FAILURE_CLASSES}
    feasible = n - infeasible
    work_s = sum(float(x["seconds"]) for x in s)
    return {
        "episodes": n,
        "solved": solved,
        "success_rate": solved / n if n else 0.0,
        "infeasible": infeasible,
        "solved_feasible": solved_feasible,
        "feasible_success_rate": solved_feasible / feasible if feasible else None,
        "mean_final_contact_error_mm": _mean([x["final_contact_error_mm"] for x in measured]),
        "mean_final_angle_error_deg": _mean([x["final_angle_error_deg"] for x in measured]),
        "mean_steps": _mean([float(x["steps"]) for x in s]),
        "solved_pushes_only": sum(bool(x.get("pushes_only")) for x in s),
        "solved_with_regrasp": sum(bool(x["success"]) and not x.get("pushes_only") for x in s),
        "executed_primitives": {
            k: sum(int(x.get("executed_primitives", {}).get(k, 0)) for x in s)
            for k in ("translation", "rotation", "regrasp")
        },
        "primitive_methods": dict(
            sorted(
                sum(
                    (collections.Counter(x.get("primitive_methods", {})) for x in s),
                    collections.Counter(),
                ).items()
            )
        ),
        "first_plans": {
            k: sum(x["expert_first_plan"] == k for x in s) for k in ("in-hand", "regrasp", "")
        },
        "failures": {c: len(v) for c, v in failures.items()},
        "expert_budget_exhausted": sum(bool(x.get("expert_budget_exhausted")) for x in s),
        "env_failures": dict(
            sorted(collections.Counter(f for x in s for f in x.get("env_failures", [])).items())
        ),
        "solved_within_3mm_5deg": sum(
            bool(x["success"])
            and x["final_contact_error_mm"] <= 3.0
            and x["final_angle_error_deg"] <= 5.0
            for x in s
        ),
        "failed_episodes": failures,
        "infeasible_episodes": [x["index"] for x in s if x["infeasible"]],
        "seconds": seconds,
        "episode_seconds_total": work_s,
        "episodes_per_minute_per_core": 60.0 * n / work_s if work_s > 0 else math.nan,
    }


def timed_collect(config: RolloutConfig, **kw: Any) -> tuple[list[EpisodeRecord], float]:
    """:func:`collect` and its wall time, seconds."""
    t0 = time.perf_counter()
    recs = collect(config, **kw)
    return recs, time.perf_counter() - t0
