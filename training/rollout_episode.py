"""One expert episode in YumiInHand-v0, recorded step by step (Minari buffer fields)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.expert.policy import INFEASIBLE, RUNNING, DmgExpertPolicy

#: Failure classes of the JSON report.
FAILURE_CLASSES = ("planner_infeasible", "execution_slip", "drop", "timeout")
#: The env's documented step ``info`` keys (``YumiInHand-v0``, docs/envs.md), all recorded.
ENV_INFO_KEYS = (
    "is_success",
    "contact_error_m",
    "angle_error_rad",
    "primitive_ok",
    "held",
    "sim_unstable",
    "sim_time_s",
    "failure",
    "reward_success",
    "contact_slip_m",
    "grasp_contact_in_object",
    "grasp_secondary_contact_in_object",
    "grasp_finger_direction_in_object",
    "s2_slide_m",
    "s2_turn_rad",
    "goal_node",
    "goal_component",
    "primitive_method",
    "primitive_method_tried",
)
#: The expert's per-decision info: its status code, and whether the decision ran out of
#: its feasibility checks (:meth:`~planners.expert.policy.DmgExpertPolicy.decision_info`).
EXPERT_INFO_KEYS = ("expert_status", "expert_budget_exhausted")
#: Info keys recorded per step: the env's step info plus the expert's.
INFO_KEYS = (*ENV_INFO_KEYS, *EXPERT_INFO_KEYS)
#: The info keys whose values are strings (``""`` for none); stored as UTF-8 strings.
STRING_INFO_KEYS = ("failure", "primitive_method", "primitive_method_tried")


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
        infos: Per :data:`INFO_KEYS` key, (T + 1, ...) arrays (the reset row first);
            :data:`STRING_INFO_KEYS` as numpy ``str_`` arrays.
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


def _reset_info(env: Any, obs: dict[str, Any], reset_info: dict[str, Any]) -> dict[str, Any]:
    """The info row of the reset observation, with every key of a step's info.

    The env's own step-info rule at the reset state (no primitive yet: ``primitive_ok``,
    no failure, no slip, no ``S2`` motion, no method) plus the reset info's goal node and
    component.
    """
    from dmg_gym.envs.inhand.result import NO_MOTION

    o = obs["observation"]
    held = bool(o[13] > 0.0 and o[14] > 0.0)
    row = env.unwrapped.observer.info(obs, True, held, False, NO_MOTION)
    row.update(reset_info)
    row.update(primitive_method="", primitive_method_tried="")
    return {k: row[k] for k in ENV_INFO_KEYS}


def _info_arrays(infos: list[dict[str, Any]]) -> dict[str, npt.NDArray[Any]]:
    """Per :data:`INFO_KEYS` key, the (T + 1, ...) array of the rows (strings as ``str_``)."""
    out: dict[str, npt.NDArray[Any]] = {}
    for k in INFO_KEYS:
        if k in STRING_INFO_KEYS:
            out[k] = np.asarray([str(i[k]) for i in infos], dtype=np.str_)
        else:
            out[k] = np.asarray([i[k] for i in infos])
    return out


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
    obs, reset_info = env.reset(seed=seed)
    first_row = {
        **_reset_info(env, obs, reset_info),
        "expert_status": RUNNING,
        "expert_budget_exhausted": False,
    }
    expert.reset()
    observations = [obs]
    actions: list[dict[str, Any]] = []
    rewards: list[float] = []
    terms: list[bool] = []
    truncs: list[bool] = []
    infos = [first_row]
    decided: dict[str, Any] = {"expert_budget_exhausted": False}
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
        infos.append({**{k: info[k] for k in ENV_INFO_KEYS}, "expert_status": status, **decided})
        return obs, bool(term), bool(trunc), info

    while True:
        action, st = expert.predict(obs)
        status = int(st)
        decided = expert.decision_info()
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
        infos[-1]["expert_budget_exhausted"] |= decided["expert_budget_exhausted"]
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
        "expert_budget_exhausted": summ["budget_exhausted_decisions"] > 0,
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
        infos=_info_arrays(infos),
        summary=summary,
    )
