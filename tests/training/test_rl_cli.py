"""dmg-gym train / evaluate-push end to end (tiny runs), run folder, JSON, seeds, CLI errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest
import yaml
from rl_helpers import ENV_ID, cli, error_lines, evaluate_json, tiny_config

from dmg_gym.cli import main
from dmg_gym.envs.push.scripted import ScriptedPushPolicy
from training.evaluate import run_episode, summarize

ROOT = Path(__file__).resolve().parents[2]
FIELDS = ("success_rate", "mean_final_error_mm", "mean_final_error_deg", "mean_steps", "drops")


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One tiny training run per algorithm through the CLI."""
    base = tmp_path_factory.mktemp("rl")
    out = {}
    for algo, steps in (("sac", 400), ("ppo", 256)):
        folder = base / algo
        argv = ["train", "--algo", algo, "--timesteps", str(steps), "--seed", "3"]
        argv += ["--out", str(folder), "--config", str(tiny_config(algo, base)), "--no-progress"]
        assert main(argv) == 0
        out[algo] = folder
    return out


@pytest.mark.parametrize("algo", ["sac", "ppo"])
@pytest.mark.sim
def test_train_writes_the_run_folder(runs: dict[str, Path], algo: str) -> None:
    d = runs[algo]
    assert (d / "model.zip").is_file() and (d / "learning_curve.png").stat().st_size > 1000
    assert not list(d.glob(".*tmp*")), "temp files left behind"
    assert list((d / "tb").rglob("events.out.tfevents.*"))
    assert list((d / "checkpoints").glob(f"{algo}_*_steps.zip"))
    assert sorted(p.name for p in (d / "monitor").glob("*.csv")) == [
        "0.monitor.csv",
        "1.monitor.csv",
    ]
    cfg = yaml.safe_load((d / "config.yml").read_text())
    assert (cfg["env_id"], cfg["algo"], cfg["seed"], cfg["n_envs"]) == (ENV_ID, algo, 3, 2)
    assert cfg["env_kwargs"]["task"] == "translation" and cfg["drop_penalty"] is True
    assert cfg["trained_timesteps"] >= cfg["timesteps"]
    assert "--timesteps" in cfg["command"] and cfg["hyperparams"]["policy"] == "MultiInputPolicy"
    if algo == "sac":
        assert cfg["hyperparams"]["replay_buffer_class"] == "HerReplayBuffer"
        assert cfg["hyperparams"]["learning_starts"] == 220  # the --config file was used


@pytest.mark.sim
def test_evaluate_json_fields_and_same_goals(
    runs: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    reports = {
        a: evaluate_json(capsys, runs[a] / "model.zip", "--episodes", "2", "--seed", "7")
        for a in ("sac", "ppo")
    }
    for rep in reports.values():
        assert rep["env_id"] == ENV_ID and rep["seeds"] == [7, 8]
        for who in ("learned", "scripted"):
            assert all(k in rep[who] for k in FIELDS)
            assert 0.0 <= rep[who]["success_rate"] <= 1.0 and rep[who]["episodes"] == 2
    # the scripted push does not depend on the model: same seeded goals, same numbers
    assert reports["sac"]["scripted"] == reports["ppo"]["scripted"]
    # ... and they are those of the scripted policy on reset seeds 7, 8 of the trained env
    env = gym.make(ENV_ID, task="translation", reward_type="sparse")
    expected = summarize([run_episode(ScriptedPushPolicy(env), env, s) for s in (7, 8)])
    env.close()
    assert reports["sac"]["scripted"] == pytest.approx(expected)


@pytest.mark.sim
def test_evaluate_is_reproducible_and_randomize_changes_physics(
    runs: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    model = runs["sac"] / "model.zip"
    a = evaluate_json(capsys, model, "--episodes", "2", "--seed", "11", "--randomize")
    b = evaluate_json(capsys, model, "--episodes", "2", "--seed", "11", "--randomize")
    assert a == b
    assert a["randomize"] and a["env_kwargs"]["mass_range_kg"] == [0.05, 0.2]
    nominal = evaluate_json(capsys, model, "--episodes", "2", "--seed", "11")
    assert "mass_range_kg" not in nominal["env_kwargs"]
    assert nominal["scripted"] != a["scripted"]


@pytest.mark.sim
def test_evaluate_text_table(runs: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    model = str(runs["ppo"] / "model.zip")
    code, out, _ = cli(
        capsys, "evaluate-push", "--model", model, "--episodes", "1", "--hold-at-goal"
    )
    assert code == 0 and "success rate" in out and "scripted" in out and "learned_hold" in out


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["evaluate-push", "--model", "missing/model.zip"], "does not exist"),
        (["train", "--algo", "dqn", "--timesteps", "10", "--out", "x"], "invalid choice"),
        (["train", "--timesteps", "10", "--out", "x", "--task", "juggle"], "--task must be"),
        (["train", "--env", "dmg_gym/Nope-v0", "--timesteps", "10", "--out", "x"], "no hyperp"),
        (["train", "--timesteps", "0", "--out", "x"], "timesteps must be"),
        (["evaluate-push", "--model", "MODEL", "--episodes", "0"], "--episodes"),
    ],
)
@pytest.mark.sim
def test_cli_errors_exit_2_with_one_error_line(
    argv: list[str],
    needle: str,
    capsys: pytest.CaptureFixture[str],
    runs: dict[str, Path],
    tmp_path: Path,
) -> None:
    argv = [str(runs["sac"] / "model.zip") if a == "MODEL" else a for a in argv]
    argv = [str(tmp_path / a) if a in ("x",) else a for a in argv]
    code, _, err = cli(capsys, *argv)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error:"), err
    assert needle in lines[0]
    assert not (tmp_path / "x").exists()


def test_evaluate_rejects_a_file_that_is_not_a_model(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "model.zip"
    bad.write_text("not a zip")
    code, _, err = cli(capsys, "evaluate-push", "--model", str(bad))
    assert code == 2 and error_lines(err)[0].startswith("error:") and "not a stable" in err


def test_without_torch_the_package_and_build_work_and_train_says_what_to_install(
    tmp_path: Path,
) -> None:
    code = (
        "import sys, importlib.abc\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('torch', 'stable_baselines3'):\n"
        "            raise ImportError('blocked ' + name)\n"
        "sys.meta_path.insert(0, Block())\n"
        "import dmg_gym, planners, training.config, training.plot_curve\n"
        "from dmg_gym.cli import main\n"
        "assert main(['build', 'box', '--json']) == 0\n"
        f"sys.exit(main(['train', '--timesteps', '10', '--out', {str(tmp_path / 'r')!r}]))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 2, out.stderr
    lines = error_lines(out.stderr)
    assert len(lines) == 1 and "pip install 'dmg-gym[rl]'" in lines[0]
    assert '"nodes"' in out.stdout or "{" in out.stdout
