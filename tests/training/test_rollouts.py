"""Expert rollouts: Minari dataset contents, replay, worker/Ray independence, refusal, resume.

Also the recorded info keys (every key the env documents, strings included), the dataset
card and that a failed run leaves nothing behind.
"""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401
from dmg_gym.cli import main
from training.rollout_episode import (
    ENV_INFO_KEYS,
    FAILURE_CLASSES,
    INFO_KEYS,
    STRING_INFO_KEYS,
    EpisodeRecord,
)
from training.rollout_store import (
    CARD_FILE,
    CARD_KEY,
    dataset_dir,
    decode_strings,
    open_scratch,
    save_episode,
    scratch_dir,
)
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


def _same_info(stored: object, seen: object, key: str) -> None:
    """A stored info value equals the env's: strings decoded, floats to 1e-9."""
    if key in STRING_INFO_KEYS:
        assert decode_strings([stored])[0] == seen, key
    elif isinstance(seen, bool | np.bool_ | int | np.integer):
        assert stored == seen, key
    else:
        np.testing.assert_allclose(stored, seen, atol=1e-9, err_msg=key)


@pytest.mark.sim
def test_recorded_actions_replay_to_the_recorded_observations_and_infos(one_worker) -> None:
    env = gym.make(ENV_ID, object="stairs", task="in-hand")
    for i, ep in enumerate(_episodes("rt/one-v0")):
        obs, info = env.reset(seed=i)
        for k in obs:
            assert np.array_equal(obs[k], ep.observations[k][0])
        for k in info:  # the reset info's goal node and component
            _same_info(ep.infos[k][0], info[k], k)
        np.testing.assert_array_equal(
            ep.infos["grasp_contact_in_object"][0], obs["achieved_goal"][:3]
        )
        for t in range(len(ep.rewards)):
            action = {k: ep.actions[k][t] for k in ep.actions}
            obs, reward, _, _, info = env.step(action)
            assert reward == ep.rewards[t]
            for k in obs:
                np.testing.assert_allclose(obs[k], ep.observations[k][t + 1], atol=1e-9)
            for k in ENV_INFO_KEYS:
                _same_info(ep.infos[k][t + 1], info[k], k)
    env.close()


@pytest.mark.sim
def test_every_documented_info_key_round_trips_through_minari(one_worker) -> None:
    for ep in _episodes("rt/one-v0"):
        rows = len(ep.rewards) + 1
        assert set(ep.infos) == set(INFO_KEYS)
        assert {"failure", "primitive_ok", "contact_slip_m", "primitive_method"} <= set(ep.infos)
        for k in INFO_KEYS:
            assert len(ep.infos[k]) == rows, k
        for k in ("grasp_contact_in_object", "grasp_secondary_contact_in_object"):
            assert ep.infos[k].shape == (rows, 3) and ep.infos[k].dtype == np.float64
        direction = ep.infos["grasp_finger_direction_in_object"]
        np.testing.assert_allclose(np.linalg.norm(direction, axis=1), 1.0, atol=1e-9)
        assert ep.infos["primitive_ok"].dtype == np.bool_
        failures = decode_strings(ep.infos["failure"])
        methods = decode_strings(ep.infos["primitive_method"])
        assert failures[0] == "" and methods[0] == ""  # the reset row
        ok = ep.infos["primitive_ok"]
        for t in range(1, rows):  # a refused primitive has no method, but a failure
            if not ok[t]:
                assert methods[t] == "" and failures[t] != "", (t, methods[t], failures[t])
        assert set(methods) <= {"", "push", "arc", "drag", "regrasp"}
        assert np.all(ep.infos["contact_slip_m"] >= 0.0)


@pytest.mark.sim
def test_the_card_holds_env_kwargs_seeds_and_the_success_table(one_worker) -> None:
    import minari

    ds = minari.load_dataset("rt/one-v0")
    card = ds.storage.metadata[CARD_KEY]
    assert card["env_id"] == ENV_ID
    assert card["env_kwargs"] == {"object": "stairs", "task": "in-hand"}
    assert card["seeds"]["first"] == 0 and card["seeds"]["list"] == list(range(N))
    assert card["expert"]["lookahead"] is True and card["expert"]["dmg_gym_version"]
    summary = {
        k: v for k, v in one_worker.items() if k not in ("dataset", "config", "resumed_episodes")
    }
    assert card["summary"]["solved"] == summary["solved"]
    assert card["summary"]["failures"] == summary["failures"]
    assert set(card["info_keys"]) == set(INFO_KEYS)
    text = (dataset_dir("rt/one-v0") / CARD_FILE).read_text()
    for needle in (ENV_ID, "object='stairs'", "task='in-hand'", "seeds 0..2", "## Results"):
        assert needle in text, needle
    assert f"| {N} | {summary['solved']} |" in text
    description = ds.storage.metadata["description"]
    assert "object='stairs'" in description and "seeds 0..2" in description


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


def _fake_record(index: int) -> EpisodeRecord:
    infos = {k: np.zeros(2) for k in INFO_KEYS}
    return EpisodeRecord(
        index=index,
        seed=index,
        observations={"observation": np.zeros((2, 17))},
        actions={"type": np.zeros(1, dtype=np.int64)},
        rewards=np.zeros(1),
        terminations=np.zeros(1, dtype=bool),
        truncations=np.ones(1, dtype=bool),
        infos=infos,
        summary={"index": index},
    )


def _tree(root: str) -> list[str]:
    from pathlib import Path

    return sorted(str(p.relative_to(root)) for p in Path(root).rglob("*"))


@pytest.mark.parametrize(
    ("error", "code"),
    [(KeyboardInterrupt, 130), (None, 2)],
    ids=["interrupted", "bad-input-in-an-episode"],
)
@pytest.mark.parametrize("resume", [False, True], ids=["plain", "resume"])
def test_a_failed_run_leaves_nothing_unless_resumable(
    datasets, monkeypatch, capsys, error, code, resume
) -> None:
    # Episode 0 finishes (saved to the scratch folder), episode 1 fails: Ctrl-C, or an
    # env that cannot set up the task (run_one turns it into an InvalidParameterError).
    # No env is made: the episodes are fakes.
    import training.rollouts as rollouts

    def fake(env, expert, index, seed):
        if index == 1:
            raise (error or RuntimeError)("no task of this family")
        return _fake_record(index)

    monkeypatch.setattr(rollouts, "_env_and_expert", lambda *a: (None, None))
    monkeypatch.setattr(rollouts, "run_episode", fake)
    dataset_id = f"fail-{resume:d}/ds-v0"
    before = _tree(datasets)
    argv = [*ARGS, "--episodes", "3", "--dataset-id", dataset_id]
    assert main([*argv, "--resume"] if resume else argv) == code
    err = capsys.readouterr().err
    assert err.startswith("error:") and err.count("\n") == 1
    assert not dataset_dir(dataset_id).exists()
    if resume:  # the finished episode stays for the next --resume run
        assert sorted(p.name for p in scratch_dir(dataset_id).iterdir()) == [
            "config.json",
            "episode_000000.npz",
        ]
        from training.rollout_store import discard_scratch

        discard_scratch(dataset_id, [scratch_dir(dataset_id).parent])
    assert _tree(datasets) == before
