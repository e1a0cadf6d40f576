"""Expert rollouts: Minari dataset contents, replay, worker/Ray independence, refusal, resume."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401
from dmg_gym.cli import main
from training.rollout_episode import FAILURE_CLASSES
from training.rollout_store import dataset_dir, open_scratch, save_episode, scratch_dir
from training.rollouts import RolloutConfig, collect

ENV_ID = "dmg_gym/YumiInHand-v0"
ARGS = ["rollouts", "--object", "stairs", "--task", "in-hand", "--seed", "0", "--no-progress"]
N = 3


@pytest.fixture(scope="module")
def datasets(tmp_path_factory) -> str:
    root = tmp_path_factory.mktemp("minari")
    mp = pytest.MonkeyPatch()
    mp.setenv("MINARI_DATASETS_PATH", str(root))
    yield str(root)
    mp.undo()


@pytest.fixture(scope="module")
def one_worker(datasets, capsys_module) -> dict:
    return capsys_module("--dataset-id", "rt/one-v0", "--workers", "1")


@pytest.fixture(scope="module")
def capsys_module(datasets):
    import contextlib
    import io

    def run(*extra: str) -> dict:
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            code = main([*ARGS, "--episodes", str(N), *extra, "--json"])
        assert code == 0
        return json.loads(buf.getvalue())

    return run


def _episodes(dataset_id: str) -> list:
    import minari

    ds = minari.load_dataset(dataset_id)
    return list(ds.iterate_episodes())


def _same(a: list, b: list) -> bool:
    if len(a) != len(b):
        return False
    for x, y in zip(a, b, strict=True):
        for part in ("observations", "actions"):
            for k in x.__getattribute__(part):
                if not np.array_equal(getattr(x, part)[k], getattr(y, part)[k]):
                    return False
        if not (
            np.array_equal(x.rewards, y.rewards)
            and np.array_equal(x.terminations, y.terminations)
            and np.array_equal(x.truncations, y.truncations)
        ):
            return False
    return True


@pytest.mark.sim
def test_report_and_dataset_contents(one_worker) -> None:
    rep = one_worker
    for key in (
        "episodes",
        "success_rate",
        "infeasible",
        "mean_final_contact_error_mm",
        "mean_final_angle_error_deg",
        "seconds",
        "dataset",
        "failures",
    ):
        assert key in rep
    assert rep["episodes"] == N and rep["dataset"]["id"] == "rt/one-v0"
    assert set(rep["failures"]) == set(FAILURE_CLASSES)
    assert rep["solved"] + sum(rep["failures"].values()) == N  # every failure classified
    assert rep["success_rate"] == pytest.approx(rep["solved"] / N)
    import minari

    spec = minari.load_dataset("rt/one-v0").spec.env_spec
    assert spec.id == ENV_ID and spec.kwargs == {"object": "stairs", "task": "in-hand"}
    eps = _episodes("rt/one-v0")
    assert len(eps) == N
    for ep in eps:
        t = len(ep.rewards)
        assert t >= 1 and ep.observations["achieved_goal"].shape == (t + 1, 8)
        assert ep.actions["regrasp"].shape == (t, 16)
        assert bool(ep.terminations[-1] or ep.truncations[-1])
        assert set(ep.infos) >= {"is_success", "contact_error_m", "expert_status"}


@pytest.mark.sim
def test_recorded_actions_replay_to_the_recorded_observations(one_worker) -> None:
    env = gym.make(ENV_ID, object="stairs", task="in-hand")
    for i, ep in enumerate(_episodes("rt/one-v0")):
        obs, _ = env.reset(seed=i)
        for k in obs:
            assert np.array_equal(obs[k], ep.observations[k][0])
        for t in range(len(ep.rewards)):
            action = {k: ep.actions[k][t] for k in ep.actions}
            obs, reward, _, _, _ = env.step(action)
            assert reward == ep.rewards[t]
            for k in obs:
                np.testing.assert_allclose(obs[k], ep.observations[k][t + 1], atol=1e-9)
    env.close()


@pytest.mark.sim
def test_two_workers_give_the_same_dataset(one_worker, capsys_module) -> None:
    rep = capsys_module("--dataset-id", "rt/two-v0", "--workers", "2")
    assert rep["solved"] == one_worker["solved"]
    assert _same(_episodes("rt/one-v0"), _episodes("rt/two-v0"))


@pytest.mark.sim
def test_rerun_with_the_same_id_refuses(one_worker, capsys) -> None:
    before = sorted(p.name for p in dataset_dir("rt/one-v0").rglob("*"))
    code = main([*ARGS, "--episodes", "1", "--dataset-id", "rt/one-v0"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error:") and "--overwrite" in err and "--resume" in err
    assert sorted(p.name for p in dataset_dir("rt/one-v0").rglob("*")) == before


@pytest.mark.sim
def test_interrupted_run_leaves_no_dataset_and_resumes(one_worker, datasets) -> None:
    cfg = RolloutConfig(ENV_ID, "stairs", "in-hand", N, 0)
    open_scratch("rt/resume-v0", cfg.to_dict(), resume=False)
    first = collect(RolloutConfig(ENV_ID, "stairs", "in-hand", 1, 0))[0]
    save_episode(scratch_dir("rt/resume-v0"), first)  # as if killed after episode 0
    assert not dataset_dir("rt/resume-v0").exists()
    code = main([*ARGS, "--episodes", str(N), "--dataset-id", "rt/resume-v0", "--resume"])
    assert code == 0 and not scratch_dir("rt/resume-v0").exists()
    assert _same(_episodes("rt/one-v0"), _episodes("rt/resume-v0"))


@pytest.mark.sim
def test_ray_local_instance_gives_the_same_episodes(one_worker) -> None:
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        recs = collect(RolloutConfig(ENV_ID, "stairs", "in-hand", N, 0), ray_address="auto")
    finally:
        ray.shutdown()
    eps = _episodes("rt/one-v0")
    for r, ep in zip(recs, eps, strict=True):
        for k in r.observations:
            assert np.array_equal(r.observations[k], ep.observations[k])
        for k in r.actions:
            assert np.array_equal(r.actions[k], ep.actions[k])
        assert np.array_equal(r.rewards, ep.rewards)


@pytest.mark.parametrize("bad_id", ["rt/no-version", "rt/bad-vx"])
def test_malformed_dataset_id_is_one_error_line(datasets, capsys, bad_id) -> None:
    code = main([*ARGS, "--episodes", "1", "--dataset-id", bad_id])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error:") and err.count("\n") == 1
    assert "-v<version>" in err and not (dataset_dir("rt/one-v0").parent / "no-version").exists()


def test_an_episode_declared_infeasible_is_not_solved_among_the_feasible() -> None:
    from types import SimpleNamespace

    from training.rollouts import summarize

    base = {"held": True, "final_contact_error_mm": 1.0, "final_angle_error_deg": 2.0}
    base |= {"steps": 1, "seconds": 1.0, "expert_first_plan": "in-hand"}
    outcomes = [(True, False, ""), (False, False, "execution_slip"), (True, True, "")]
    recs = [
        SimpleNamespace(summary={**base, "index": i, "success": s, "infeasible": x, "failure": f})
        for i, (s, x, f) in enumerate(outcomes)
    ]
    rep = summarize(recs, 1.0)  # type: ignore[arg-type]
    # the third starts within the env's tolerance, but the planner declared it infeasible
    assert rep["solved"] == 2 and rep["success_rate"] == pytest.approx(2 / 3)
    assert rep["infeasible"] == 1 and rep["solved_feasible"] == 1
    assert rep["feasible_success_rate"] == pytest.approx(0.5)
    assert rep["infeasible_episodes"] == [2] and rep["failed_episodes"]["execution_slip"] == [1]
    assert rep["mean_final_angle_error_deg"] == pytest.approx(2.0)


@pytest.mark.sim
def test_no_lookahead_runs_the_expert_without_its_dry_runs(datasets, capsys) -> None:
    # mug in-hand seed 23, pushes only: every first step the env accepts ends in a refused one. With
    # the lookahead the expert declares it infeasible before any motion; without it, it
    # turns the cup and gives up there (an execution slip).
    argv = ["rollouts", "--object", "mug", "--task", "in-hand", "--seed", "23", "--no-drags"]
    reports = {}
    for name, extra in (("seeing", []), ("blind", ["--no-lookahead"])):
        code = main(
            [
                *argv,
                "--episodes",
                "1",
                "--dataset-id",
                f"rt/mug-{name}-v0",
                *extra,
                "--no-progress",
                "--json",
            ]
        )
        assert code == 0
        reports[name] = json.loads(capsys.readouterr().out)
    assert reports["seeing"]["failures"]["planner_infeasible"] == 1
    assert reports["seeing"]["infeasible"] == 1
    assert reports["blind"]["failures"]["execution_slip"] == 1
    assert reports["blind"]["infeasible"] == 0
    assert reports["blind"]["config"]["lookahead"] is False
    assert "lookahead" not in reports["seeing"]["config"]


@pytest.mark.parametrize("bad", [None, 1, "yes"])
def test_lookahead_must_be_a_bool(bad) -> None:
    from planners.errors import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="lookahead"):
        RolloutConfig(lookahead=bad)
