"""The give of a regrasp: the first gripper grasps the object where planned, though it sags."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401
from planners.expert.policy import DmgExpertPolicy
from planners.expert.steps import REGRASP


@pytest.mark.sim
def test_mug_rim_handover_gives_back_at_the_planned_grasp() -> None:
    # mug regrasp seed 28: a take by the rim, the give straight to the goal on the handle.
    # The cup sags in the rim grip while the first gripper comes round, so a give aimed at
    # the carry's first placing lands millimetres from the goal (docs/tuning.md#place-object).
    env = gym.make("dmg_gym/YumiInHand-v0", object="mug", task="regrasp")
    try:
        expert = DmgExpertPolicy(env)
        obs, _ = env.reset(seed=28)
        expert.reset()
        action, _ = expert.predict(obs)
        step = expert.episodes[0].last
        assert step is not None and step.kind == REGRASP
        obs, _, terminated, _, info = env.step(action)
        assert info["primitive_ok"] and not terminated
        landed = obs["achieved_goal"][:3]
        assert np.linalg.norm(landed - step.expected_contact) < 2e-3
        assert info["is_success"]  # the planned grasp is the goal
    finally:
        env.close()


def test_a_take_grips_a_thin_wall_firmer_than_a_thick_one() -> None:
    from dmg_gym.envs.inhand.regrasp import TAKE_FORCE_N, take_force
    from dmg_gym.robot.kinematics import MAX_GRIP_FORCE

    assert take_force(0.004) == TAKE_FORCE_N == MAX_GRIP_FORCE  # the mug's 4 mm rim
    assert take_force(0.0) == TAKE_FORCE_N  # an opening not known
    assert take_force(0.010) is None and take_force(0.05) is None  # the hold force


@pytest.mark.sim
def test_a_thick_take_does_not_knock_the_slab_out_of_the_holders_grasp(monkeypatch) -> None:
    # stairs in-hand seed 22: the regrasp to the goal, offered for a refused turn, takes
    # the slab; closing at once with 20 N knocks it out of the holder's grasp (a drop,
    # docs/tuning.md#take-force). With the hold force the episode is solved.
    import dmg_gym.envs.inhand.regrasp as regrasp

    openings: list[float] = []

    def recorded(opening_m: float) -> float | None:
        openings.append(opening_m)
        return take_force(opening_m)

    take_force = regrasp.take_force
    monkeypatch.setattr(regrasp, "take_force", recorded)
    # pushes only: with drags the expert needs no handover in this task
    env = gym.make("dmg_gym/YumiInHand-v0", object="stairs", task="in-hand", drags=False)
    try:
        expert = DmgExpertPolicy(env)
        obs, _ = env.reset(seed=22)
        expert.reset()
        info: dict = {}
        for _ in range(10):
            action, status = expert.predict(obs)
            if int(status) != 0:
                break
            obs, _, terminated, _, info = env.step(action)
            assert not terminated  # not dropped
        assert openings and min(openings) >= regrasp.THIN_WALL_M  # a thick take was made
        assert expert.episode_summary()["status"] == "reached"
        assert info["is_success"] and info["held"] and info["contact_error_m"] <= 0.003
    finally:
        env.close()
