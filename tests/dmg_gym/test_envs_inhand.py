"""YumiInHand-v0: API, determinism, validation and primitive accuracy on built-in objects."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from envs_helpers import checked, flat

from dmg_gym.envs.push_geometry import contact_stays_on_face, rear_clear_after

ENV_ID = "dmg_gym/YumiInHand-v0"


def _action(kind: int, t=(0.0, 0.0, 0.0), gamma: float = 0.0, regrasp=None) -> dict:
    return {
        "type": kind,
        "translation_m": np.asarray(t, dtype=np.float64),
        "rotation_rad": np.array([gamma]),
        "regrasp": np.zeros(12) if regrasp is None else np.asarray(regrasp, dtype=np.float64),
    }


def _angle(goal: np.ndarray) -> float:
    return float(np.arctan2(goal[6], goal[7]))


@pytest.fixture(scope="module")
def env() -> gym.Env:
    e = gym.make(ENV_ID)
    yield e
    e.close()


def test_check_env_passes_without_other_warnings(env: gym.Env) -> None:
    assert checked(env.unwrapped) == []


def test_reset_is_seeded(env: gym.Env) -> None:
    a, _ = env.reset(seed=11)
    b, _ = env.reset(seed=11)
    c, _ = env.reset(seed=12)
    assert np.array_equal(flat(a), flat(b)) and not np.array_equal(flat(a), flat(c))


def test_non_finite_action_raises_before_touching_sim(env: gym.Env) -> None:
    env.reset(seed=0)
    t0 = env.unwrapped.data.time
    with pytest.raises(ValueError, match="finite"):
        env.step(_action(0, (0.0, np.nan, 0.0)))
    assert env.unwrapped.data.time == t0


def _feasible_translation(e: gym.Env, length: float) -> tuple[dict, np.ndarray]:
    """Reset seeds until a grasp-plane direction keeps the grasp on its faces, clear of the base."""
    u = e.unwrapped
    for seed in range(40):
        obs, _ = e.reset(seed=seed)
        pose = u.executor.grasp_pose(u.first)
        opening = float(obs["observation"][12 if u.first == "right" else 11])
        for t in (np.array([0.0, length, 0.0]), np.array([0.0, -length, 0.0])):
            if contact_stays_on_face(u.env_object, pose, t, opening) and rear_clear_after(
                u.env_object, pose, t, 0.0, 0.02
            ):
                return obs, t
    raise AssertionError("no feasible 20 mm translation found")


@pytest.mark.xfail(reason="primitive accuracy depends on the push physics; see issue 5 report")
@pytest.mark.parametrize("obj", ["box", "stairs"])
def test_translation_primitive_moves_contact_20mm(obj: str) -> None:
    e = gym.make(ENV_ID, object=obj)
    obs, t = _feasible_translation(e, 0.02)
    before = obs["achieved_goal"].copy()
    obs, _, term, _, info = e.step(_action(0, t))
    moved = float(np.linalg.norm(obs["achieved_goal"][:3] - before[:3]))
    assert not term and info["held"]
    assert moved == pytest.approx(0.020, abs=0.002)
    e.close()


@pytest.mark.parametrize(
    "obj",
    [
        "box",
        pytest.param(
            "stairs",
            marks=pytest.mark.xfail(
                reason="primitive accuracy depends on the push physics; see issue 5 report"
            ),
        ),
    ],
)
def test_rotation_primitive_turns_finger_30deg(obj: str) -> None:
    e = gym.make(ENV_ID, object=obj)
    obs, _ = e.reset(seed=1)
    before = _angle(obs["achieved_goal"])
    obs, _, term, _, info = e.step(_action(1, gamma=np.radians(30.0)))
    turned = np.degrees(np.angle(np.exp(1j * (_angle(obs["achieved_goal"]) - before))))
    assert not term and info["held"]
    # the DMG component frame's x is the outward normal, the grasp axis points inward
    assert abs(turned) == pytest.approx(30.0, abs=3.0)


@pytest.mark.xfail(reason="regrasp sequence not yet reliable in simulation (see issue 5 report)")
def test_regrasp_ends_held_by_first_gripper_at_planned_grasp(env: gym.Env) -> None:
    u = env.unwrapped
    env.reset(seed=2)
    cands = u.candidates
    poses = cands.poses_in_object
    # second gripper: the candidate farthest from the current grasp; first: the goal grasp
    cur = u.executor.grasp_pose(u.first)[:3, 3]
    second = int(np.argmax(np.linalg.norm(poses[:, :3, 3] - cur, axis=1)))
    first = u.goal_index

    def enc(i: int) -> np.ndarray:
        p = poses[i]
        return np.concatenate([p[:3, 3] - 0.5 * cands.openings_m[i] * p[:3, 0], -p[:3, 2]])

    _obs, _, term, _, info = env.step(_action(2, regrasp=np.concatenate([enc(second), enc(first)])))
    assert info["held"] and not term
    assert info["contact_error_m"] < 0.005
