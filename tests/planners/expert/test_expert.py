"""DMG expert: graph cache, goal-vector mapping, action conversion, SB3 interface, solved tasks."""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401
from dmg_gym.envs.inhand.goals import candidate_vector
from planners.dmg.graph_io import load_graph
from planners.dmg.params import DmgParams
from planners.expert.alternatives import step_allowed
from planners.expert.graph_cache import graph_cache_path, load_or_build_graph
from planners.expert.policy import GAVE_UP, INFEASIBLE, REACHED, RUNNING, DmgExpertPolicy
from planners.expert.steps import REGRASP, ROTATE, TRANSLATE, Step, noop_action
from planners.mesh.objects import load_builtin
from planners.planning.goal_grasp import map_vector, vector_errors

ENV_ID = "dmg_gym/YumiInHand-v0"


@pytest.fixture(scope="module")
def env() -> gym.Env:
    e = gym.make(ENV_ID, object="stairs", task="in-hand")
    yield e
    e.close()


@pytest.fixture(scope="module")
def expert(env: gym.Env) -> DmgExpertPolicy:
    return DmgExpertPolicy(env)


def test_graph_cache_written_once_and_read_back(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    mesh = load_builtin("box")
    params = DmgParams(area_res_m=0.02)
    path = graph_cache_path(mesh, params)
    assert path.parent == tmp_path / "dmg-gym" / "graphs"
    assert path.name.endswith(".npz") and "-" in path.stem
    g1, p1 = load_or_build_graph(mesh, params, "box")
    assert p1 == path and path.is_file()
    stamp = path.stat().st_mtime_ns
    g2, _ = load_or_build_graph(mesh, params, "box")
    assert path.stat().st_mtime_ns == stamp  # read, not rewritten
    g3 = load_graph(path)
    assert g3.n_nodes == g2.n_nodes and np.array_equal(g3.node_angles, g2.node_angles)
    assert g2.n_nodes == g1.n_nodes and g2.object_digest == g1.object_digest
    assert np.allclose(g2.node_contacts_in_object, g1.node_contacts_in_object)
    other = graph_cache_path(mesh, DmgParams(area_res_m=0.015))
    assert other != path  # the parameters are part of the key


@pytest.mark.sim
def test_goal_vectors_of_candidates_map_back_to_their_states(env: gym.Env, expert) -> None:
    u = env.unwrapped
    cands = u.candidates
    rng = np.random.default_rng(0)
    for i in rng.choice(len(cands.openings_m), 25, replace=False).tolist():
        m = map_vector(expert.ctx, candidate_vector(u.env_object, cands, i), spread_bins=0)
        assert m.state.node == cands.states[i, 1]
        assert m.state.bin == cands.states[i, 3]
        pose = cands.poses_in_object[i]
        contact = pose[:3, 3] - 0.5 * cands.openings_m[i] * pose[:3, 0]
        assert np.linalg.norm(m.grasp.contact_in_object - contact) < 1e-6
        assert m.grasp.finger_direction_in_object @ -pose[:3, 2] > math.cos(math.radians(0.5))


def test_step_actions_in_the_holding_frame() -> None:
    # object frame rotated 90 deg about z in the TCP frame: x_O -> y_T, y_O -> -x_T
    obs = np.zeros(17)
    obs[3:6], obs[6:9] = (0.0, 1.0, 0.0), (-1.0, 0.0, 0.0)
    c, d = np.zeros(3), np.array([0.0, 0.0, 1.0])
    t = Step(TRANSLATE, c, d, translation_in_object=np.array([0.01, 0.0, 0.02])).action(obs)
    assert t["type"] == TRANSLATE and np.allclose(t["translation_m"], [0.0, 0.01, 0.02])
    r = Step(ROTATE, c, d, rotation_rad=0.3).action(obs)
    assert r["type"] == ROTATE and np.allclose(r["rotation_rad"], [0.3])
    g = Step(REGRASP, c, d, regrasp=np.arange(12) / 100).action(obs)
    assert g["type"] == REGRASP and np.allclose(g["regrasp"][:12], np.arange(12) / 100)
    assert g["regrasp"].shape == (16,) and not np.any(g["regrasp"][12:])  # no S2
    n = noop_action()
    assert n["type"] == TRANSLATE and not np.any(n["translation_m"])


@pytest.mark.sim
def test_blocked_goal_angle_gives_up_with_noop(env: gym.Env, expert) -> None:
    obs, _ = env.reset(seed=3)
    g = expert.ctx.graph
    m = map_vector(expert.ctx, obs["desired_goal"], spread_bins=0)
    blocked = np.flatnonzero(~g.node_angles[m.state.node])
    assert blocked.size, "stairs nodes have blocked angles (the finger hits the walls)"
    phi = blocked[len(blocked) // 2] * g.params.angle_res_rad
    bad = {k: v.copy() for k, v in obs.items()}
    bad["desired_goal"][6:8] = math.sin(phi), math.cos(phi)
    action, status = expert.predict(bad, episode_start=np.array([True]))
    assert status.shape == () and int(status) == INFEASIBLE
    assert action["type"] == TRANSLATE and not np.any(action["translation_m"])
    assert expert.episode_summary()["status"] == "infeasible"


@pytest.mark.sim
def test_predict_accepts_a_vecenv_batch_of_one(env: gym.Env, expert) -> None:
    obs, _ = env.reset(seed=0)
    batch = {k: v[None] for k, v in obs.items()}
    actions, status = expert.predict(batch, episode_start=np.array([True]))
    assert status.shape == (1,) and actions["type"].shape == (1,)
    assert actions["translation_m"].shape == (1, 3) and actions["regrasp"].shape == (1, 16)
    single, one = expert.predict(obs, episode_start=np.array([True]))
    assert np.shape(one) == () and int(one) == int(status[0])
    assert single["type"] == actions["type"][0]
    assert np.array_equal(single["rotation_rad"], actions["rotation_rad"][0])


def _solve(env: gym.Env, expert: DmgExpertPolicy, seed: int) -> tuple[dict, int]:
    obs, _ = env.reset(seed=seed)
    expert.reset()
    info: dict = {}
    for _ in range(20):
        action, status = expert.predict(obs)
        if int(status) != RUNNING:
            return info, int(status)
        obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            break
    return info, int(expert.predict(obs)[1])


#: Seeded stairs tasks the expert solves (from ``dmg-gym rollouts --object stairs --task
#: in-hand|regrasp --episodes 20 --seed 0 --json``, see docs/results/expert.md): in-hand seeds
#: 0 (a handover straight to the goal) and 8 (two slides, then a handover whose grippers
#: come in narrowed next to the step), regrasp seeds 2 and 3 (one handover to the goal).
SOLVED_SEEDS = {"in-hand": (0, 8), "regrasp": (2, 3)}


@pytest.mark.parametrize("task", ["in-hand", "regrasp"])
@pytest.mark.sim
def test_expert_solves_seeded_tasks_within_tolerance(task: str) -> None:
    e = gym.make(ENV_ID, object="stairs", task=task)
    ex = DmgExpertPolicy(e)
    for seed in SOLVED_SEEDS[task]:
        info, status = _solve(e, ex, seed)
        assert status == REACHED, (seed, ex.episode_summary())
        assert info["is_success"] and info["held"]
        # the task's tolerances (the expert stops within 2.5 mm and 4 deg)
        assert info["contact_error_m"] <= 0.003
        assert info["angle_error_rad"] <= math.radians(5.0)
    e.close()


class _RefusingEnv:
    """Stand-in for the unwrapped env: refuses every primitive (no push point anywhere)."""

    def __init__(self, inner) -> None:
        self._inner = inner
        self.candidates = inner.candidates
        self.env_object = inner.env_object

    def translation_feasible(self, t) -> bool:
        return False

    def rotation_feasible(self, r) -> bool:
        return False

    def regrasp_feasible(self, a) -> bool:
        return False


@pytest.mark.sim
def test_refused_first_step_gives_up_before_any_motion(env: gym.Env) -> None:
    from training.rollout_episode import classify

    ex = DmgExpertPolicy(env)
    ex.env = _RefusingEnv(env.unwrapped)
    obs, _ = env.reset(seed=0)
    action, status = ex.predict(obs, episode_start=np.array([True]))
    summ = ex.episode_summary()
    assert int(status) == GAVE_UP and summ["executed"] == 0 and summ["refused"]
    assert action["type"] == TRANSLATE and not np.any(action["translation_m"])
    assert classify(summ["status"], False, False, False, False, refused_at_start=True) == (
        "planner_infeasible"
    )
    assert classify("gave-up", False, False, False, False) == "execution_slip"


def test_refused_rotation_alternative_goes_the_other_way_round_if_not_longer() -> None:
    from planners.expert.feasible import alternatives
    from planners.expert.steps import MAX_ROTATION_RAD

    c, d = np.zeros(3), np.array([0.0, 0.0, 1.0])
    (alt,) = list(alternatives(Step(ROTATE, c, d, rotation_rad=3.5)))
    total = sum(s.rotation_rad for s in alt)
    assert total == pytest.approx(3.5 - 2 * math.pi)
    assert all(abs(s.rotation_rad) <= MAX_ROTATION_RAD + 1e-12 for s in alt)
    # a small refused turn is not replaced by eleven pushes the long way round
    assert list(alternatives(Step(ROTATE, c, d, rotation_rad=0.5))) == []
    halves = list(alternatives(Step(TRANSLATE, c, d, translation_in_object=np.array([0.02, 0, 0]))))
    assert [h[0].translation_in_object[0] for h in halves] == pytest.approx([0.01, 0.005])
    assert halves[0][0].expected_contact[0] == pytest.approx(-0.01)


@pytest.mark.sim
def test_evaluate_policy_runs_the_expert(env: gym.Env, expert) -> None:
    from stable_baselines3.common import evaluation

    mean, _ = evaluation.evaluate_policy(
        expert, env, n_eval_episodes=1, deterministic=True, warn=False
    )
    assert np.isfinite(mean) and -20.0 <= mean <= 0.0
    assert expert.episodes[0].status in (REACHED, GAVE_UP, INFEASIBLE, RUNNING)


def test_vector_errors_wrap_the_angle() -> None:
    a = np.array([0, 0, 0, 0, 0, 0, math.sin(3.1), math.cos(3.1)])
    b = np.array([0.003, 0.004, 0, 0, 0, 0, math.sin(-3.1), math.cos(-3.1)])
    pos, ang = vector_errors(a, b)
    assert pos == pytest.approx(0.005) and ang == pytest.approx(2 * math.pi - 6.2)


def test_refused_slide_alternatives_split_it_along_the_tcp_axes() -> None:
    from planners.expert.feasible import alternatives

    # R_TCP_object: a quarter turn about z (object x = TCP y)
    r_to = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    obs = np.zeros(17)
    obs[3:6], obs[6:9] = r_to[:, 0], r_to[:, 1]
    t = np.array([0.012, 0.0, 0.009])  # object frame: TCP (0, 12, 9) mm
    step = Step(TRANSLATE, t.copy(), np.array([0.0, 0.0, 1.0]), translation_in_object=t)
    legs = list(alternatives(step, obs))[:2]
    for pair in legs:
        assert sum(s.translation_in_object for s in pair) == pytest.approx(t)
        in_tcp = [r_to @ s.translation_in_object for s in pair]
        assert all(np.count_nonzero(np.abs(v) > 1e-12) == 1 for v in in_tcp)  # one axis each
        assert pair[-1].expected_contact == pytest.approx(step.expected_contact)
    assert r_to @ legs[1][0].translation_in_object == pytest.approx([0, 0, 0.009])


@pytest.mark.sim
def test_near_goal_grasps_stay_on_the_goal_component_nearest_first(env: gym.Env) -> None:
    """Nearest by mm + deg, on the goal's component, never the goal's own grasp."""
    from planners.expert.feasible import candidate_grasp6
    from planners.expert.goal_grasps import NEAR_GOAL_TRIES, near_goal_grasps, same_grasp

    u = env.unwrapped
    u.reset(seed=3)
    c = u.candidates
    contacts = (
        c.poses_in_object[:, :3, 3] - 0.5 * c.openings_m[:, None] * c.poses_in_object[:, :3, 0]
    )
    goal6 = candidate_grasp6(u, u.goal_index)
    comp = u.env_object.graph.node_component[c.states[:, 1]]
    out = near_goal_grasps(u, goal6)
    assert len(out) == NEAR_GOAL_TRIES
    idx = [int(np.argmin(np.linalg.norm(contacts - g[:3], axis=1))) for g in out]
    assert all(comp[i] == comp[u.goal_index] for i in idx)  # the goal's DMG component
    assert not any(same_grasp(g, goal6) for g in out)
    score = [
        1e3 * float(np.linalg.norm(g[:3] - goal6[:3]))
        + math.degrees(math.acos(float(np.clip(g[3:6] @ goal6[3:6], -1.0, 1.0))))
        for g in out
    ]
    assert score == sorted(score)
    # a filter: only the grasps it accepts, still nearest first
    far = [g for g in out[1:]]
    kept = near_goal_grasps(u, goal6, lambda g: not np.allclose(g, out[0]))
    assert not any(np.allclose(g, out[0]) for g in kept) and np.allclose(kept[0], far[0])
    assert near_goal_grasps(u, goal6, lambda g: False) == []


@pytest.mark.sim
def test_a_regrasp_that_missed_is_not_sent_again(env: gym.Env, expert) -> None:
    """After a regrasp that left the contact > 5 mm from its plan, its second grasp is out."""
    from planners.expert.policy import EpisodeState

    obs, _ = env.reset(seed=0)
    expert.reset()
    ep: EpisodeState = expert.episodes[0]
    a = np.arange(12, dtype=np.float64) * 0.01
    off = obs["achieved_goal"][:3] + np.array([0.02, 0.0, 0.0])
    missed = Step(REGRASP, off, np.zeros(3), regrasp=a)
    assert step_allowed(ep, missed)
    ep.last, ep.plans = missed, 1
    expert._act(ep, obs["observation"], obs["achieved_goal"])
    assert len(ep.failed_regrasps) == 1 and np.allclose(ep.failed_regrasps[0], a[:6])
    again = Step(REGRASP, np.zeros(3), np.zeros(3), regrasp=np.concatenate([a[:6], -a[6:]]))
    assert not step_allowed(ep, again)  # same second grasp, other first grasp
    other = Step(REGRASP, np.zeros(3), np.zeros(3), regrasp=a + 0.001)
    assert step_allowed(ep, other)


@pytest.mark.sim
def test_turns_before_slide_only_through_free_bins(env: gym.Env, expert) -> None:
    """A refused slide's next turns are made first only where the DMG has them free."""
    from planners.expert.feasible import turns_before_slide

    obs, _ = env.reset(seed=6)  # stairs: start pair free from 175 to 240 deg only
    start = map_vector(expert.ctx, obs["achieved_goal"])
    free = np.flatnonzero(expert.ctx.table.joint[start.state.pair])
    k = expert.ctx.graph.params.n_angles
    lo, hi = free.min() * 2 * math.pi / k, free.max() * 2 * math.pi / k
    assert lo + 0.1 < start.angle_rad < hi - 0.1
    c, d = np.zeros(3), np.array([1.0, 0.0, 0.0])
    slide = Step(TRANSLATE, c, d, translation_in_object=np.array([0.01, 0.0, 0.0]))
    inside = -0.5 * (start.angle_rad - lo)  # stays in the free range, split in two turns
    half = Step(ROTATE, c, d, rotation_rad=inside / 2)
    rest = [slide, half, half]
    turns = turns_before_slide(expert.ctx, start, rest)
    assert turns and sum(s.rotation_rad for s in turns) == pytest.approx(inside)
    assert all(s.kind == ROTATE for s in turns)
    assert np.allclose(turns[0].expected_contact, start.grasp.contact_in_object)
    beyond = Step(ROTATE, c, d, rotation_rad=(hi - start.angle_rad) + 0.3)  # into blocked bins
    assert turns_before_slide(expert.ctx, start, [slide, beyond]) == []
    regrasp = Step(REGRASP, c, d)  # turns after a regrasp belong to the next grasp
    assert turns_before_slide(expert.ctx, start, [regrasp, half]) == []


@pytest.mark.sim
def test_alternative_regrasps_avoid_grasps_already_reached(env: gym.Env, monkeypatch) -> None:
    """Besides the goal, first grasps the episode reached (or holds now) are not offered."""
    import planners.expert.feasible as feasible

    u = env.unwrapped
    obs, _ = env.reset(seed=8)
    goal = obs["desired_goal"][:3]
    near = feasible.near_goal_grasps(u, feasible.candidate_grasp6(u, u.goal_index))
    assert len(near) >= 2
    seen: list[list[np.ndarray]] = []
    monkeypatch.setattr(
        feasible, "executable_regrasps", lambda env, firsts, avoid: seen.append(firsts) or iter(())
    )
    c, d = np.zeros(3), np.zeros(3)
    list(
        feasible.regrasp_alternative(
            u,
            DmgExpertPolicy(env).ctx,
            obs["desired_goal"],
            Step(TRANSLATE, c, d),
            [near[0].copy()],
            [],
        )
    )
    firsts = seen[-1]
    assert np.allclose(firsts[0][:3], goal, atol=1e-3)  # the goal grasp first, always
    assert not any(feasible.same_grasp(f, near[0]) for f in firsts)
    assert any(feasible.same_grasp(f, near[1]) for f in firsts)
    assert feasible.regrasp_firsts(u, firsts[0], None, [firsts[0]])[0] is firsts[0]


@pytest.mark.sim
def test_regrasp_alternative_falls_back_to_the_nearest_grasp_of_each_node(
    env: gym.Env, monkeypatch
) -> None:
    """No landing where the in-hand plan can start is reachable: the nearest grasps next.

    Stairs regrasp 1: no gripper reaches the goal from the start, nor a landing whose
    next in-hand step is executable; from the nearest contact of another node (7 mm /
    31 deg off) the next plan regrasps on to the goal.
    """
    import planners.expert.feasible as feasible

    u = env.unwrapped
    obs, _ = env.reset(seed=8)
    seen: list[list[np.ndarray]] = []
    monkeypatch.setattr(
        feasible, "executable_regrasps", lambda env, firsts, avoid: seen.append(firsts) or iter(())
    )
    c, d = np.zeros(3), np.zeros(3)
    ctx = DmgExpertPolicy(env).ctx
    step = Step(TRANSLATE, c, d)
    list(feasible.regrasp_alternative(u, ctx, obs["desired_goal"], step, [], [], lambda g: False))
    assert len(seen) == 2  # the goal (no landing accepted), then the fallback
    goal6 = feasible.candidate_grasp6(u, u.goal_index)
    fallback = feasible.nearest_node_grasps(u, goal6)
    assert fallback and all(any(feasible.same_grasp(f, g) for g in seen[1]) for f in fallback)
    assert not any(feasible.same_grasp(f, seen[0][0]) for f in seen[1])
    seen.clear()
    list(feasible.regrasp_alternative(u, ctx, obs["desired_goal"], step, [], []))
    assert len(seen) == 1  # without a landing check, one list as before


def test_executable_regrasps_try_all_candidates_after_the_spread() -> None:
    """A second grasp outside the first spread of candidates is still found."""
    from types import SimpleNamespace

    import planners.expert.feasible as feasible
    from dmg_gym.envs.common.candidates import GraspCandidates

    n = 3 * feasible.REGRASP_TRIES
    poses = np.repeat(np.eye(4)[None], n, axis=0)
    poses[:, 0, 3] = np.arange(n) * 1e-3  # farther from the centre of mass one by one
    target = 1  # the spread takes every third candidate: 0, 3, 6, ...
    fake = SimpleNamespace(
        candidates=GraspCandidates(
            poses, np.zeros(n), np.zeros((n, 4), dtype=np.int64), np.ones(n, dtype=bool)
        ),
        env_object=SimpleNamespace(mesh=SimpleNamespace(center_mass=np.zeros(3))),
        regrasp_feasible=lambda a: bool(abs(a[0] - target * 1e-3) < 1e-9),
    )
    first = np.arange(6, dtype=np.float64)
    found = list(feasible.executable_regrasps(fake, [first]))
    assert len(found) == 1 and found[0][0] == pytest.approx(target * 1e-3)
    assert np.allclose(found[0][6:], first)


@pytest.mark.sim
def test_regrasp_refused_when_the_taker_base_meets_the_holder(
    env: gym.Env, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Stairs seed 7: a taker whose base runs into the holder's closes on nothing.

    The handover in question (second grasp 10 deg off the stairs' -z axis) also
    takes the taker's j6 to the IK's 0.02 rad clamp on the approach (predicted and
    simulated, with the volume checks off), which the path check does not refuse since
    the TCP stays on its line; the control is the same second contact with the axis along
    -z (j6 stays 0.08 rad clear in simulation, the taker's finger and base still run into
    the holder's base 11 mm short of the grasp) and a first grasp it can be given back at.
    """
    import dmg_gym.envs.inhand.handover_path as handover_path
    import dmg_gym.envs.inhand.regrasp as regrasp
    from dmg_gym.robot.path_check import PathParams

    u = env.unwrapped
    env.reset(seed=7)
    first = np.array([0.04444444, 0.035, 0.0, 1.0, 0.0, 0.0])
    # a handover from this state the checks accept (it succeeds in simulation)
    ok = np.concatenate([[0.03, 0.0037037, 0.03481481, 0.0, -0.81915204, -0.57357644], first])
    assert u.regrasp_feasible(ok)
    old = np.array([0.00458333, 0.02, 0.01375, -0.17364818, 0.0, -0.98480775])
    old = np.concatenate([old, first])
    a = np.array([0.00458333, 0.02, 0.01375, 0.0, 0.0, -1.0])
    a = np.concatenate([a, [0.04555556, 0.02, 0.00533333, 1.0, 0.0, 0.0]])
    assert not u.regrasp_feasible(a) and not u.regrasp_feasible(old)
    monkeypatch.setattr(regrasp, "gripper_bases_meet", lambda *args: False)
    assert not u.regrasp_feasible(a)  # the taker's fingers also meet the holder's base
    monkeypatch.setattr(regrasp, "fingers_meet_base", lambda *args: False)
    assert u.regrasp_feasible(a)  # refused for the two grippers' volumes only
    assert u.regrasp_feasible(old)  # refused for the volumes only: j6 at the clamp is no reason
    strict = PathParams(limit_margin_rad=0.05)  # the margin of the IK solutions at its ends
    monkeypatch.setattr(handover_path, "HANDOVER_PATH", strict)
    assert not u.regrasp_feasible(old)  # j6 comes within 0.05 rad of its limit on the way
    assert u.regrasp_feasible(a)


@pytest.mark.sim
def test_expert_does_not_turn_the_slab_corner_into_the_base() -> None:
    """Two-posts in-hand seed 10: a turn that brings the slab's corner into the base drops it.

    The plan turns the finger 64 deg near the slab's corner; the env refuses that turn and
    the expert reaches the goal another way (a handover) with the object held.
    """
    e = gym.make(ENV_ID, object="two-posts", task="in-hand")
    ex = DmgExpertPolicy(e)
    info, status = _solve(e, ex, 10)
    assert status == REACHED, ex.episode_summary()
    assert info["held"] and info["contact_error_m"] <= 0.003
    e.close()


@pytest.mark.sim
def test_goal_no_gripper_can_come_in_to_is_met_by_a_stand_in() -> None:
    """Stairs regrasp seed 33 drawn with every candidate allowed: the goal's finger box
    sits in the wall (1.8 mm), so every regrasp straight to it is refused, and without a
    stand-in the expert goes to a candidate 15 deg off, from where no turn is executable;
    a grasp 2 mm back is approachable and meets the goal. The env's own rule
    (fingertips-only) does not draw such goals, so it is restored for the expert only after
    the draw."""
    import planners.expert.feasible as feasible
    import planners.expert.goal_grasps as goal_grasps
    from planners.planning.goal_grasp import vector_grasp

    e = gym.make(ENV_ID, object="stairs", task="regrasp")
    u = e.unwrapped
    ctx = u.env_object.ctx
    own = u.candidates
    u.candidates = dataclasses.replace(own, fingertips_only=np.ones(len(own.openings_m), bool))
    obs, _ = e.reset(seed=33)
    u.candidates = own
    assert not own.fingertips_only[u.goal_index]
    g = vector_grasp(ctx, obs["desired_goal"])
    goal6 = np.concatenate([g.contact_in_object, g.finger_direction_in_object])
    assert not u.grasp_approachable(goal6)
    assert not u.grasp_approachable(np.full(6, np.nan))
    for bad in (np.zeros(0), goal6[:5], np.concatenate([goal6, goal6]), np.full(6, 1e9)):
        assert not u.grasp_approachable(bad)  # empty, short, long, far off the object
    stand_ins = goal_grasps.goal_stand_ins(u, ctx, goal6)
    assert 1 <= len(stand_ins) <= goal_grasps.GOAL_STAND_INS
    for s in stand_ins:
        assert u.grasp_approachable(s)
        assert np.linalg.norm(s[:3] - goal6[:3]) <= goal_grasps.MAX_STAND_IN_SHIFT_M + 1e-9
        assert math.degrees(math.acos(np.clip(s[3:] @ goal6[3:], -1, 1))) <= 3.0 + 1e-6
    c, d = np.zeros(3), np.zeros(3)
    (alt,) = list(
        feasible.regrasp_alternative(u, ctx, obs["desired_goal"], Step(TRANSLATE, c, d), [], [])
    )
    _, _, _, _, info = e.step(alt[0].action(obs["observation"]))
    # the stand-in lies up to 2 mm / 3 deg off the goal, so the regrasp meets the env's
    # success (5 mm / 10 deg), with the stand-in's own offset plus the handover's error
    assert info["primitive_ok"] and info["held"] and info["is_success"]
    assert info["contact_error_m"] <= goal_grasps.MAX_STAND_IN_SHIFT_M + 0.002
    e.close()


@pytest.mark.sim
def test_handover_taker_not_dragged_off_by_the_holder_backing_off() -> None:
    """Stairs in-hand seed 2: a taker's finger touching the holder's base drags the
    object out of the taker's grasp as the holder backs off (a drop); the env refuses such
    handovers, and another one reaches the goal."""
    e = gym.make(ENV_ID, object="stairs", task="in-hand")
    ex = DmgExpertPolicy(e)
    info, status = _solve(e, ex, 2)
    assert status == REACHED, ex.episode_summary()
    assert info["held"] and info["contact_error_m"] <= 0.003
    assert info["angle_error_rad"] <= math.radians(5.0)
    e.close()


@pytest.mark.sim
def test_handover_whose_take_turns_off_its_line_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    """Two-posts regrasp seed 31: a take predicted 13.6 mm / 0.055 rad off its line drops
    the slab (a 0.08 rad bound accepts it); the 0.05 rad bound refuses it."""
    import dmg_gym.envs.inhand.handover_path as handover_path
    from dmg_gym.robot.path_check import PathParams

    e = gym.make(ENV_ID, object="two-posts", task="regrasp")
    u = e.unwrapped
    obs, _ = e.reset(seed=31)
    lax = PathParams(limit_margin_rad=0.01, max_pos_error_m=0.025, max_rot_error_rad=0.08)
    with monkeypatch.context() as m:
        m.setattr(handover_path, "HANDOVER_PATH", lax)
        action, _ = DmgExpertPolicy(e).predict(obs)
        assert int(action["type"]) == 2 and u.regrasp_feasible(action["regrasp"])
    assert not u.regrasp_feasible(action["regrasp"])
    e.close()
