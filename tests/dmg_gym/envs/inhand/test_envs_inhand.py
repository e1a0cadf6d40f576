"""YumiInHand-v0: API, determinism, validation and primitive accuracy on built-in objects."""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from envs_helpers import checked, flat

pytestmark = pytest.mark.sim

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


def test_feasibility_queries_refuse_bad_input(env: gym.Env) -> None:
    env.reset(seed=0)
    u = env.unwrapped
    for t in ([0.0, np.nan, 0.0], [0.0, 0.0, np.inf], [0.0, 0.0, 0.0], [0.0, 0.0, 1e9]):
        assert not u.translation_feasible(t)  # non-finite, empty or far beyond the object
    assert not u.rotation_feasible(float("nan"))
    assert not u.rotation_feasible(0.0)
    assert not u.regrasp_feasible(np.full(12, np.nan))
    assert not u.regrasp_feasible(np.zeros(5))  # wrong length
    assert not u.regrasp_feasible(np.full(12, 1e6))  # nowhere near the object


#: Grasp-plane directions tried for a 20 mm translation (holder TCP frame, t_z >= 0).
DIRECTIONS = [np.array([0.0, np.sin(a), np.cos(a)]) for a in np.radians(np.arange(-90, 91, 30))]
OBJECTS = ["box", "stairs", "two-posts", "cylinder", "mug"]
SEEDS = range(120)  # a stairs slide of 20 mm first fits the plates at seed 87


def _first_feasible(e: gym.Env, feasible, seeds: range = SEEDS) -> tuple[dict, object]:
    """First (seed order) reset whose state admits an action, with that action's parameter."""
    for seed in seeds:
        obs, _ = e.reset(seed=seed)
        for cand in feasible(e.unwrapped):
            return obs, cand
    pytest.fail(f"no feasible primitive in seeds {seeds} (see the env docstring)")


#: Seeds searched for a 20 mm slide where :data:`SEEDS` has none: the mug's is feasible at
#: 1 of 300 seeded states, seed 240 (``bench_inhand_accuracy.py --primitives translation
#: --max-seeds 300``): most push points lie on the cup, beyond the 40 mm lever.
TRANSLATION_SEEDS = {"mug": range(240, 250)}


TRANSLATION_CASES = [
    "box",
    "stairs",
    "two-posts",
    "cylinder",
    # the cup hangs 35-70 mm beyond the fingertips: at the enlarged grasp's 3 N it swung
    # 30-110 deg in the grasp (0 of 4 states within 2 mm); the slide now keeps the grip
    # whose torsional friction carries the weight's twist (slide_grip_force)
    "mug",
]


@pytest.mark.parametrize("obj", TRANSLATION_CASES)
def test_translation_primitive_moves_contact_20mm(obj: str) -> None:
    e = gym.make(ENV_ID, object=obj)
    obs, t = _first_feasible(
        e,
        lambda u: [0.02 * d for d in DIRECTIONS if u.translation_feasible(0.02 * d)],
        TRANSLATION_SEEDS.get(obj, SEEDS),
    )
    before = obs["achieved_goal"].copy()
    obs, _, term, _, info = e.step(_action(0, t))
    moved = float(np.linalg.norm(obs["achieved_goal"][:3] - before[:3]))
    assert not term and info["held"] and info["primitive_ok"]
    assert moved == pytest.approx(0.020, abs=0.002)
    e.close()


def test_a_slide_that_tilts_the_object_moves_the_principal_contact_20mm() -> None:
    # stairs seed 116 drawn with every candidate allowed (its goal, unused here, puts a
    # finger side in a step, which the env's own rule refuses): the object tilts on the
    # spherical tips about an axis across the grasp, so the grasp centre and the two
    # contacts move by different amounts. The slide is P-controlled on the principal
    # contact, by which the env measures the grasp (docs/tuning.md#slide-control)
    e = gym.make(ENV_ID, object="stairs")
    u: Any = e.unwrapped
    own = u.candidates
    u.candidates = dataclasses.replace(own, fingertips_only=np.ones(len(own.openings_m), bool))
    obs, _ = e.reset(seed=116)
    u.candidates = own
    assert own.fingertips_only[u.start_index] and not own.fingertips_only[u.goal_index]
    t = next(0.02 * d for d in DIRECTIONS if u.translation_feasible(0.02 * d))
    centre = u.executor.grasp_pose(u.first)[:3, 3].copy()
    after, _, term, _, info = e.step(_action(0, t))
    assert not term and info["held"] and info["primitive_ok"]
    moved = float(np.linalg.norm(after["achieved_goal"][:3] - obs["achieved_goal"][:3]))
    assert moved == pytest.approx(0.020, abs=0.001)
    # the case is the tilting one: the grasp centre moved more than 1 mm farther
    centre_moved = float(np.linalg.norm(u.executor.grasp_pose(u.first)[:3, 3] - centre))
    assert centre_moved > moved + 0.001
    e.close()


def test_infeasible_translation_is_refused_without_moving() -> None:
    env = gym.make(ENV_ID, drags=False)
    env.reset(seed=0)
    u = env.unwrapped
    assert not u.translation_feasible([0.0, 0.0, -0.02])  # would need a push from the base
    t0 = u.data.time
    _, _, _, _, info = env.step(_action(0, (0.0, 0.0, -0.02)))
    assert not info["primitive_ok"] and u.data.time == t0
    assert info["primitive_method"] == ""
    env.close()


@pytest.mark.parametrize(
    ("obj", "sign"),
    [
        *((o, s) for o in OBJECTS for s in (1.0, -1.0)),
    ],
)
def test_rotation_primitive_turns_finger_30deg(obj: str, sign: float) -> None:
    gamma = sign * np.radians(30.0)
    e = gym.make(ENV_ID, object=obj)
    obs, _ = _first_feasible(e, lambda u: [gamma] if u.rotation_feasible(gamma) else [])
    before = _angle(obs["achieved_goal"])
    obs, _, term, _, info = e.step(_action(1, gamma=gamma))
    turned = np.degrees(np.angle(np.exp(1j * (_angle(obs["achieved_goal"]) - before))))
    assert not term and info["held"] and info["primitive_ok"]
    # the action is the plan's gamma: the change of the angle in achieved_goal
    assert turned == pytest.approx(np.degrees(gamma), abs=3.0)
    assert info["failure"] == ""
    e.close()


def _encode(u, i: int) -> np.ndarray:
    c = u.candidates
    p = c.poses_in_object[i]
    return np.concatenate([p[:3, 3] - 0.5 * c.openings_m[i] * p[:3, 0], -p[:3, 2]])


@pytest.mark.parametrize(
    "obj",
    [
        "box",
        # the first feasible state (seed 0) carries the slab a half turn (179.99 deg),
        # whose direction the end poses do not fix: it goes through a planned half-way
        # pose (handover_path.carry_vias, docs/tuning.md#carry-split)
        "stairs",
        "two-posts",
        "cylinder",
        # the first feasible state's farthest second grasp is on the rim (a handover-only
        # grasp): it ends 4.28 mm from the planned grasp (bench_inhand_accuracy: 9 of 10
        # within 5 mm)
        "mug",
    ],
)
def test_regrasp_ends_held_by_first_gripper_at_planned_grasp(obj: str) -> None:
    e = gym.make(ENV_ID, object=obj)

    def feasible(u) -> list[np.ndarray]:
        # second gripper: far candidates first; first gripper: the episode's goal grasp
        poses = u.candidates.poses_in_object
        cur = u.executor.grasp_pose(u.first)[:3, 3]
        order = np.argsort(-np.linalg.norm(poses[:, :3, 3] - cur, axis=1))
        for s in order[:200:5]:
            a = np.concatenate([_encode(u, int(s)), _encode(u, u.goal_index)])
            if u.regrasp_feasible(a):
                return [a]
        return []

    _obs, regrasp = _first_feasible(e, feasible)
    _obs, _, term, _, info = e.step(_action(2, regrasp=regrasp))
    assert info["held"] and info["primitive_ok"] and not term
    assert info["contact_error_m"] < 0.005
    # the second gripper let go: only the first gripper's fingertips press the object
    o = _obs["observation"]
    assert o[13] > 10.0 and o[14] > 10.0 and o[15] == 0.0 and o[16] == 0.0
    e.close()


def test_a_take_that_unloads_the_holders_principal_tip_goes_on() -> None:
    # stairs seed 6, the far second grasp first and the goal as the first gripper's new
    # grasp (bench_inhand_accuracy's regrasp): when the taker closes (19.5 / 9.7 N on its
    # tips) the holder's principal tip comes off the object (0 N, 12.2 N on the other);
    # asked, it would refuse a take the taker holds, and the object would stay 31.5 mm
    # from the planned grasp (failure 'execution'). Only the taker's own two tips are asked
    e = gym.make(ENV_ID, object="stairs")
    e.reset(seed=6)
    u: Any = e.unwrapped
    poses = u.candidates.poses_in_object
    cur = u.executor.grasp_pose(u.first)[:3, 3]
    order = np.argsort(-np.linalg.norm(poses[:, :3, 3] - cur, axis=1))
    regrasp = next(
        a
        for a in (
            np.concatenate([_encode(u, int(s)), _encode(u, u.goal_index)]) for s in order[:200:5]
        )
        if u.regrasp_feasible(a)
    )
    _obs, _, term, _, info = e.step(_action(2, regrasp=regrasp))
    assert info["held"] and info["primitive_ok"] and not term and info["failure"] == ""
    assert info["contact_error_m"] < 0.005
    e.close()


def test_a_holder_next_to_a_step_lets_go_narrowed() -> None:
    """Stairs regrasp 30: the holder grips a 10 mm step, fully opened its finger meets it.

    Opened to 50 mm after the take, its finger side presses the step (3-4 N) and, backing
    off, pulls the slab out of the taker's grasp (a drop). It opens only as wide as its
    approach would have come in (``release_width``), and the handover to the goal ends
    held at the goal grasp.
    """
    from dmg_gym.envs.common.push_geometry import fingers_clear
    from dmg_gym.envs.inhand.regrasp import OPEN_WIDTH_M

    e = gym.make(ENV_ID, object="stairs", task="regrasp")
    e.reset(seed=30)
    u: Any = e.unwrapped
    x = u.executor
    gap = x.ctl.tracker.grippers[x.holder].width(x.ctl.data)
    assert not fingers_clear(u.env_object, x.grasp_pose(x.holder), OPEN_WIDTH_M)
    width = x.release_width()
    assert width is not None and gap < width < OPEN_WIDTH_M
    second = np.array([0.0057, 0.0333, 0.04, -0.866, 0.5, 0.0])
    regrasp = np.concatenate([second, _encode(u, u.goal_index)])
    assert u.regrasp_feasible(regrasp)
    _obs, _, term, _, info = e.step(_action(2, regrasp=regrasp))
    assert info["held"] and info["primitive_ok"] and not term and info["failure"] == ""
    assert info["contact_error_m"] < 0.005
    e.close()


@pytest.mark.slow  # 226 s; bench/bench_expert.py sends the same actions
def test_plan_primitives_change_achieved_goal_by_the_primitive() -> None:
    """A DMG plan's translation / rotation, as the expert sends them, move achieved_goal so.

    Box, first seeds with a feasible in-hand first primitive: the contact moves along the
    plan's object-frame vector by its length (within 2 mm) and less than 30 % of it
    across, and the angle by the plan's gamma (within 3 deg). The expert sends
    ``rotation_rad = gamma`` and ``translation_m = R_TCP_O t``. Only friction carries the
    object across the pushed face: the first slide tried (seed 10, 25 deg oblique to the
    face) ends 2.1 mm across its 20 mm.
    """
    from planners.expert.policy import DmgExpertPolicy
    from planners.expert.steps import ROTATE, TRANSLATE

    e = gym.make(ENV_ID, object="box", task="in-hand")
    u: Any = e.unwrapped
    ex = DmgExpertPolicy(e)
    seen: set[int] = set()
    for seed in range(40):
        obs, _ = e.reset(seed=seed)
        ex.reset()
        action, _ = ex.predict(obs)
        step = ex.episodes[0].last
        if step is None or step.kind in seen or step.kind not in (TRANSLATE, ROTATE):
            continue
        if step.kind == ROTATE and not (
            abs(step.rotation_rad) > np.radians(8) and u.rotation_feasible(step.rotation_rad)
        ):
            continue
        if step.kind == TRANSLATE and not (
            np.linalg.norm(step.translation_in_object) > 0.008
            and u.translation_feasible(action["translation_m"])
        ):
            continue
        before = obs["achieved_goal"].copy()
        obs, _, _, _, info = e.step(action)
        if not (info["primitive_ok"] and info["held"]):
            continue  # an execution failure (drop, slip), not the convention under test
        after = obs["achieved_goal"]
        if step.kind == ROTATE:
            turned = np.angle(np.exp(1j * (_angle(after) - _angle(before))))
            assert np.degrees(turned) == pytest.approx(np.degrees(step.rotation_rad), abs=3.0)
        else:
            moved, planned = after[:3] - before[:3], step.translation_in_object
            length = float(np.linalg.norm(planned))
            along = float(moved @ planned) / length
            assert along == pytest.approx(length, abs=0.002)
            assert np.linalg.norm(moved - along * planned / length) < 0.3 * length
        seen.add(step.kind)
        if seen == {TRANSLATE, ROTATE}:
            break
    e.close()
    assert seen == {TRANSLATE, ROTATE}, f"only primitive kinds {seen} were tried in 40 seeds"


def test_mug_in_hand_goals_slide_on_the_handle_side_face() -> None:
    """The mug's handle side faces are planar (16 nodes each): in-hand goals are other nodes."""
    e = gym.make(ENV_ID, object="mug", task="in-hand")
    u: Any = e.unwrapped
    comp = u.env_object.graph.node_component
    for seed in range(3):
        obs, info = e.reset(seed=seed)
        st = u.candidates.states
        start, goal = st[u.start_index, 1], st[u.goal_index, 1]
        assert start != goal == info["goal_node"] and comp[start] == comp[goal]
        # both principal contacts on one side face of the handle (y = +-7 mm, beyond the cup)
        a, d = obs["achieved_goal"][:3], obs["desired_goal"][:3]
        assert abs(abs(d[1]) - 0.007) < 5e-4 and d[0] > 0.0439
        assert abs(abs(a[1]) - 0.007) < 1e-3 and np.sign(a[1]) == np.sign(d[1])
    e.close()


def test_refused_primitive_reports_its_failure(env: gym.Env) -> None:
    env.reset(seed=0)
    _, _, _, _, info = env.step(_action(0, (0.0, 0.0, -0.02)))
    assert info["failure"] == "unreachable" and not info["primitive_ok"]
    _, _, _, _, info = env.step(_action(2, regrasp=np.full(12, 0.9)))
    assert info["failure"] == "no_handover"
    assert info["goal_node"] == env.unwrapped.candidates.states[env.unwrapped.goal_index, 1]


def test_turn_into_the_holders_base_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    """Two-posts in-hand seed 10: a 32 deg turn brings the slab's corner into the base.

    The grasp is 15 mm from the slab's corner; the DMG (40 mm fingers, 20 mm wide) lets the
    finger turn, but the real base box (50 mm wide, 23.5 mm behind the TCP) meets the slab
    and pushes it out of the grasp (a second 32 deg turn drops it). The env refuses the
    turn before any motion, for the base only.
    """
    import dmg_gym.envs.inhand.feasibility as feasibility

    e = gym.make(ENV_ID, object="two-posts", task="in-hand")
    u: Any = e.unwrapped
    e.reset(seed=10)
    gamma = float(np.radians(-31.6))
    assert not u.rotation_feasible(gamma)
    with monkeypatch.context() as m:
        m.setattr(feasibility, "base_clear_over_turn", lambda *args: True)
        u.executor.clear_cache()  # the cached answers are the real test's
        assert u.rotation_feasible(gamma)  # refused for the base only
    u.executor.clear_cache()
    _, _, term, _, info = e.step(_action(1, gamma=gamma))
    assert not info["primitive_ok"] and info["failure"] == "no_push_point" and not term
    assert info["held"] and info["contact_slip_m"] < 1e-4
    e.close()
