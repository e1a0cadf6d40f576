"""``--pusher support`` of the rollouts: the config, the dataset's env kwargs, the CLI's errors."""

from __future__ import annotations

import pytest

from dmg_gym.cli import main
from dmg_gym.cli.rollouts import default_dataset_id
from planners.errors import InvalidParameterError
from training.rollouts import RolloutConfig


def test_support_pusher_is_in_the_env_kwargs_and_the_config() -> None:
    cfg = RolloutConfig(object="box", task="in-hand", pusher="support")
    assert cfg.env_kwargs() == {"object": "box", "task": "in-hand", "pusher": "support"}
    assert cfg.to_dict()["pusher"] == "support"


def test_arm_pusher_leaves_kwargs_and_config_as_before() -> None:
    cfg = RolloutConfig(object="box", task="any")
    assert cfg.env_kwargs() == {"object": "box", "task": "any"}
    assert "pusher" not in cfg.to_dict()


@pytest.mark.parametrize(
    ("pusher", "task"), [("support", "regrasp"), ("support", "any"), ("x", "any")]
)
def test_bad_pusher_configs_are_refused(pusher: str, task: str) -> None:
    with pytest.raises(InvalidParameterError, match="--pusher"):
        RolloutConfig(object="box", task=task, pusher=pusher)


def test_default_dataset_id_names_the_support() -> None:
    assert default_dataset_id("box", "in-hand") == "dmg-gym/box-in-hand-expert-v0"
    assert default_dataset_id("box", "in-hand", "support") == (
        "dmg-gym/box-in-hand-support-expert-v0"
    )


def test_cli_refuses_a_regrasp_task_with_the_support(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["rollouts", "--object", "box", "--pusher", "support", "--task", "regrasp"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("error:")
    assert "--task in-hand" in err[0]
