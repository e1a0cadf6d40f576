"""Shared helpers of the RL tests: tiny hyperparameter files, CLI calls with captured output."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml

from dmg_gym.cli import main
from training.config import CONFIG_DIR

ENV_ID = "dmg_gym/YumiPush-v0"

#: Per algorithm: changes that make a few hundred steps train (gradient steps/updates run).
TINY: dict[str, dict[str, Any]] = {
    "sac": {"learning_starts": 220, "batch_size": 32, "buffer_size": 5000, "checkpoint_freq": 200},
    "ppo": {"n_steps": 64, "batch_size": 32, "n_epochs": 2, "checkpoint_freq": 200},
}


def tiny_config(algo: str, folder: Path) -> Path:
    """Copy of the shipped ``<algo>.yml`` with :data:`TINY` applied, written in ``folder``."""
    table = yaml.safe_load((CONFIG_DIR / f"{algo}.yml").read_text())
    table[ENV_ID].update(TINY[algo])
    path = folder / f"{algo}_tiny.yml"
    path.write_text(yaml.safe_dump(table))
    return path


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """Run ``dmg-gym argv`` in process; ``(exit code, stdout, stderr)``."""
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse usage errors
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def error_lines(err: str) -> list[str]:
    """The stderr lines that are not MuJoCo warnings."""
    return [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("WARNING")]


def evaluate_json(capsys: pytest.CaptureFixture[str], model: Path, *extra: str) -> dict[str, Any]:
    """``dmg-gym evaluate-push --json`` of ``model``; the parsed report."""
    code, out, err = cli(capsys, "evaluate-push", "--model", str(model), "--json", *extra)
    assert code == 0, err
    return json.loads(out)
