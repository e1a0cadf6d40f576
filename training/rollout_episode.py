"""One expert episode in YumiInHand-v0, recorded step by step (Minari buffer fields)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.expert.policy import INFEASIBLE, RUNNING, DmgExpertPolicy
from planners.planning.goal_grasp import vector_errors

#: Failure classes of the JSON report.
FAILURE_CLASSES = ("planner_infeasible", "execution_slip", "drop", "timeout")
#: Info keys recorded per step (the env's step info plus the expert's status code).
INFO_KEYS = (
    "is_success",
    "contact_error_m",
    "angle_error_rad",
    "primitive_ok",
    "held",
    "sim_unstable",
    "expert_status",
)


@dataclass
class EpisodeRecord:
    """A recorded episode and its outcome.

    Attributes:
        index: Episode index ``i`` (seed ``S + i``).
        seed: Reset seed.
        observations: Per key, (T + 1, ...) arrays (the reset observation first): float64
            state keys, and with the env's ``obs_mode`` rgb / rgbd its ``uint8`` / ``float32``
            camera images.
        actions: Per action key, (T, ...) arrays.
        rewards: (T,) float64.
        terminations: (T,) bool.
        truncations: (T,) bool; the last step is truncated when the expert stopped the
            episode (goal reached or given up) or the time limit hit.
        infos: Per :data:`INFO_KEYS` key, (T + 1,) arrays (the reset row first).
        summary: JSON-able outcome: success, failure class, errors, plan kind, seconds.
    """

    index: int
    seed: int
    observations: dict[str, npt.NDArray[Any]]
    actions: dict[str, npt.NDArray[Any]]
    rewards: npt.NDArray[np.float64]
    terminations: npt.NDArray[np.bool_]
    truncations: npt.NDArray[np.bool_]
    infos: dict[str, npt.NDArray[Any]]
    summary: dict[str, Any] = field(default_factory=dict)


def _reset_info(obs: dict[str, Any]) -> dict[str, Any]:
    pos, ang = vector_errors(obs["achieved_goal"], obs["desired_goal"])
    o = obs["observation"]
    held = bool(o[13] > 0.0 and o[14] > 0.0)
    return {
        "is_success": bool(pos < 0.005 and ang < math.radians(10.0) and held),
        "contact_error_m": pos,
        "angle_error_rad": ang,
        "primitive_ok": True,
        "held": held,
        "sim_unstable": False,
    }


def _moved(action: dict[str, Any]) -> bool:
    """Whether an action asks for a motion (the expert's no-op is a zero translation)."""
    kind = int(np.asarray(action["type"]).flat[0])
    if kind == 0:
        return float(np.linalg.norm(np.asarray(action["translation_m"], dtype=np.float64))) >= 1e-4
    if kind == 1:
        return abs(float(np.asarray(action["rotation_rad"]).flat[0])) >= 1e-3
    return True


def classify(
    status: str,
    success: bool,
    terminated: bool,
    unstable: bool,
    timed_out: bool,
    refused_at_start: bool = False,
) -> str:
    """Failure class of an episode, ``""`` for a success (see :data:`FAILURE_CLASSES`).

    ``planner_infeasible``: the planner found no plan, or the env refused the first plan's
    first primitive and every alternative before any motion (no executable plan).
    """
    if success:
        return ""
    if status == "infeasible" or refused_at_start:
        return "planner_infeasible"
    if terminated or unstable:
        return "drop"
    if timed_out and status == "running":
        return "timeout"
    return "execution_slip"


def run_episode(env: Any, expert: DmgExpertPolicy, index: int, seed: int) -> EpisodeRecord:
    """Run the expert for one episode from ``env.reset(seed=seed)`` and record it.

    The episode ends when the env terminates (drop) or truncates (time limit, divergence),
    or when the expert stops (status not running): its no-op is not executed, and the
    last executed step is marked truncated.
    """
    t0 = time.perf_counter()
    obs, _ = env.reset(seed=seed)
    expert.reset()
    observations = [obs]
    actions: list[dict[str, Any]] = []
    rewards: list[float] = []
    terms: list[bool] = []
    truncs: list[bool] = []
    infos = [{**_reset_info(obs), "expert_status": RUNNING}]
    status = RUNNING
    env_failures: list[str] = []
    executed = {"translation": 0, "rotation": 0, "regrasp": 0}
    methods: dict[str, int] = {}

    def record(action: dict[str, Any]) -> tuple[Any, bool, bool, dict[str, Any]]:
        """Step the env and append the transition (with the expert's current status)."""
        obs, reward, term, trunc, info = env.step(action)
        observations.append(obs)
        actions.append(action)
        rewards.append(float(reward))
        terms.append(bool(term))
        truncs.append(bool(trunc))
        infos.append({**{k: info[k] for k in INFO_KEYS[:-1]}, "expert_status": status})
        return obs, bool(term), bool(trunc), info

    while True:
        action, st = expert.predict(obs)
        status = int(st)
        if status != RUNNING:
            break
        obs, term, trunc, info = record(action)
        env_failures.append(str(info.get("failure", "")))
        if info.get("primitive_ok") and _moved(action):
            kind = ("translation", "rotation", "regrasp")[int(np.asarray(action["type"]).flat[0])]
            executed[kind] += 1
            method = str(info.get("primitive_method", "")) or kind
            methods[method] = methods.get(method, 0) + 1
        if term or trunc:
            break
    if status != RUNNING:
        infos[-1]["expert_status"] = status
    timed_out = bool(truncs and truncs[-1] and not infos[-1]["sim_unstable"])
    if not actions:  # stopped before any step: record one no-op so the episode is valid
        record(action)
    if not (terms[-1] or truncs[-1]):
        truncs[-1] = True
    last = infos[-1]
    summ = expert.episode_summary()
    success = bool(last["is_success"])
    summary = {
        "index": index,
        "seed": seed,
        "success": success,
        "failure": classify(
            summ["status"],
            success,
            terms[-1],
            bool(last["sim_unstable"]),
            timed_out,
            refused_at_start=bool(summ.get("refused")) and summ.get("executed") == 0,
        ),
        "env_failures": [f for f in env_failures if f],
        "held": bool(last["held"]),
        "final_contact_error_mm": float(last["contact_error_m"]) * 1e3,
        "final_angle_error_deg": math.degrees(float(last["angle_error_rad"])),
        "steps": len(actions),
        "executed_primitives": executed,
        "primitive_methods": dict(sorted(methods.items())),
        "pushes_only": success and executed["regrasp"] == 0,
        "seconds": time.perf_counter() - t0,
        **{f"expert_{k}": v for k, v in summ.items()},
    }
    summary["infeasible"] = status == INFEASIBLE or summary["failure"] == "planner_infeasible"
    return EpisodeRecord(
        index=index,
        seed=seed,
        observations={k: np.stack([o[k] for o in observations]) for k in observations[0]},
        actions={k: np.stack([np.asarray(a[k]) for a in actions]) for k in actions[0]},
        rewards=np.asarray(rewards, dtype=np.float64),
        terminations=np.asarray(terms, dtype=bool),
        truncations=np.asarray(truncs, dtype=bool),
        infos={k: np.asarray([i[k] for i in infos]) for k in INFO_KEYS},
        summary=summary,
    )
