"""``dmg-gym train --object --task`` and an ``--out`` folder created with its parents."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from dmg_gym.cli import main
from planners.errors import DmgError, InvalidParameterError
from training.train import make_run_folder

pytest.importorskip("stable_baselines3")


class _StopError(DmgError):
    """Raised in place of building the training env (the test needs no training)."""


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, list[str]]:
    try:
        code = main(argv)
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, [ln for ln in err.splitlines() if ln.strip()]


def test_make_run_folder_creates_parents_and_refuses_files(tmp_path: Path) -> None:
    out = tmp_path / "runs" / "deep" / "sac"
    make_run_folder(out)
    make_run_folder(out)  # an existing folder is fine
    assert out.is_dir()
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(InvalidParameterError, match="is a file"):
        make_run_folder(blocker / "run")


def test_train_overrides_object_and_task_and_creates_out(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import training.train as train_module

    def stop(*_args: object, **_kwargs: object) -> None:
        raise _StopError("stopped before the env")

    monkeypatch.setattr(train_module, "make_env", stop)
    out = tmp_path / "runs" / "sac"  # runs/ does not exist yet
    argv = ["train", "--timesteps", "300", "--out", str(out), "--object", "cylinder"]
    code, _, err = _run([*argv, "--task", "rotation"], capsys)
    assert code == 2 and err == ["error: stopped before the env"]
    cfg = yaml.safe_load((out / "config.yml").read_text())
    # the YAML's entry has task translation and no object: both come from the command line
    assert cfg["env_kwargs"]["object"] == "cylinder" and cfg["env_kwargs"]["task"] == "rotation"
    assert cfg["env_kwargs"]["reward_type"] == "sparse"  # the rest of the entry stays
    assert "--object cylinder --task rotation" in cfg["command"]


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--task", "juggle"], "--task must be one of translation, rotation, mixed"),
        (["--object", "teapot"], "--object 'teapot' is neither"),
        (["--object", "own:nope-1"], "--object 'own:nope-1' is neither"),
    ],
)
def test_bad_overrides_are_one_error_line_before_any_folder(
    extra: list[str], needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "runs" / "x"
    code, _, err = _run(["train", "--timesteps", "10", "--out", str(out), *extra], capsys)
    assert code == 2 and len(err) == 1 and err[0].startswith("error:") and needle in err[0]
    assert not (tmp_path / "runs").exists()


def test_out_under_a_file_is_one_error_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, _, err = _run(["train", "--timesteps", "10", "--out", str(blocker / "run")], capsys)
    assert code == 2 and len(err) == 1 and err[0].startswith("error:") and "is a file" in err[0]
