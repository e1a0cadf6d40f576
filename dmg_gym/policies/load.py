"""Load a model saved by ``dmg-gym train`` with its run record (prediction only)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from dmg_gym.policies.deps import algo_class, require
from dmg_gym.policies.run_config import CONFIG_ATTR, CONFIG_NAME, RunConfig
from planners.errors import InvalidParameterError


def load_run(model_path: Path) -> tuple[Any, RunConfig]:
    """Load an SB3 model saved by :func:`training.train.train` and its run config.

    The config is read from the model's data (``dmg_gym_run_config``), else from
    ``config.yml`` next to the model.

    Raises:
        InvalidParameterError: The file is missing, not an SB3 zip, or has no run config.
    """
    if not model_path.is_file():
        raise InvalidParameterError(
            f"model file {str(model_path)!r} does not exist; train one with `dmg-gym train`"
        )
    save_util = require("stable_baselines3.common.save_util")
    try:
        data, _, _ = save_util.load_from_zip_file(model_path, load_data=True, device="cpu")
    except Exception as exc:  # zipfile.BadZipFile, KeyError, ...
        raise InvalidParameterError(
            f"{str(model_path)!r} is not a stable-baselines3 model .zip ({exc})"
        ) from exc
    raw = (data or {}).get(CONFIG_ATTR)
    side = model_path.parent / CONFIG_NAME
    if raw is None and side.is_file():
        import yaml

        raw = yaml.safe_load(side.read_text(encoding="utf-8"))
    if not isinstance(raw, dict):
        raise InvalidParameterError(
            f"{str(model_path)!r} records no env config and has no {CONFIG_NAME} next to it"
        )
    cfg = RunConfig.from_dict(raw)
    # prediction only: no replay buffer (HER's would need the training env)
    light: dict[str, Any] = {
        "buffer_size": 1,
        "replay_buffer_class": None,
        "replay_buffer_kwargs": {},
    }
    model = algo_class(cfg.algo).load(
        model_path, device="cpu", **(light if cfg.algo == "sac" else {})
    )
    return model, cfg
