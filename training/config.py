"""Hyperparameters per env id (RL Zoo-style YAML) and the resolved config of one run.

The run record itself (:class:`~dmg_gym.policies.run_config.RunConfig`, with
:data:`ALGOS`, :data:`VEC_ENVS` and :func:`env_kwargs`) lives in
:mod:`dmg_gym.policies.run_config`, which loads trained models without :mod:`training`;
it is re-exported here.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml

from dmg_gym.policies.run_config import ALGOS, VEC_ENVS, RunConfig, as_tuples, env_kwargs
from planners.atomic import atomic_path
from planners.errors import InvalidParameterError

__all__ = [
    "ALGOS",
    "CONFIG_DIR",
    "DR_KEYS",
    "RUN_KEYS",
    "VEC_ENVS",
    "RunConfig",
    "env_kwargs",
    "eval_env_kwargs",
    "load_hyperparams",
    "resolve",
    "write_yaml",
]

CONFIG_DIR = Path(__file__).resolve().parent / "configs"
#: Keys of a YAML entry that configure the run, not the algorithm's constructor.
RUN_KEYS = (
    "n_envs",
    "vec_env",
    "checkpoint_freq",
    "env_kwargs",
    "eval_randomization",
    "drop_penalty",
    "residual_scale",
    "actor_burn_in",
    "demos",
    "demo_fraction",
    "bc_steps",
    "bc_log_std",
    "bc_weight",
    "critic_warmup",
    "actor_freeze",
    "actor_update",
    "awac_temperature",
    "eval_freq",
    "eval_seed",
    "eval_episodes",
)
#: ``YumiPush-v0`` kwargs of domain randomization (dropped for nominal evaluation).
DR_KEYS = ("friction_scale_range", "mass_range_kg", "camera_pos_noise_m", "camera_rot_noise_rad")


def load_hyperparams(algo: str, env_id: str, path: Path | None = None) -> dict[str, Any]:
    """The YAML entry of ``env_id`` in ``configs/<algo>.yml`` (or in ``path``).

    Raises:
        InvalidParameterError: Unknown algorithm, or no entry for ``env_id``.
    """
    if algo not in ALGOS:
        raise InvalidParameterError(f"algo must be one of {ALGOS}, got {algo!r}")
    path = path or CONFIG_DIR / f"{algo}.yml"
    with open(path, encoding="utf-8") as f:
        table = yaml.safe_load(f) or {}
    if env_id not in table:
        raise InvalidParameterError(
            f"{path} has no hyperparameters for {env_id!r}; known: {sorted(table)}"
        )
    return copy.deepcopy(table[env_id])


def resolve(
    algo: str,
    env_id: str,
    timesteps: int,
    seed: int,
    command: str = "",
    n_envs: int | None = None,
    path: Path | None = None,
    env_overrides: dict[str, Any] | None = None,
    demos: str | None = None,
) -> RunConfig:
    """Merge the YAML entry with the command-line values into a :class:`RunConfig`.

    ``env_overrides`` (e.g. ``object`` and ``task`` from the command line) replace the
    entry's ``env_kwargs`` of the same name; ``demos`` (``--demos``) the entry's ``demos``.
    """
    entry = load_hyperparams(algo, env_id, path)
    run = {k: entry.pop(k) for k in RUN_KEYS if k in entry}
    if n_envs is not None:
        run["n_envs"] = n_envs
    if demos is not None:
        run["demos"] = demos
    if env_overrides:
        run["env_kwargs"] = {**(run.get("env_kwargs") or {}), **env_overrides}
    return RunConfig(
        env_id=env_id,
        algo=algo,
        seed=int(seed),
        timesteps=int(timesteps),
        hyperparams=entry,
        command=command,
        **run,
    )


def eval_env_kwargs(cfg: RunConfig, randomize: bool = False) -> dict[str, Any]:
    """``gym.make`` kwargs of evaluation.

    The training kwargs at nominal physics (without :data:`DR_KEYS`), plus the run's
    ``eval_randomization`` with ``randomize``.
    """
    out = {k: v for k, v in cfg.env_kwargs.items() if k not in DR_KEYS}
    if randomize:
        out.update(cfg.eval_randomization)
    return as_tuples(out)


def write_yaml(data: dict[str, Any], path: Path) -> None:
    """Write ``data`` as YAML atomically (temp file in the same folder, then ``os.replace``)."""
    with atomic_path(path, suffix=".tmp") as tmp, tmp.open("w", encoding="utf-8") as f:
        yaml.safe_dump(data, f, sort_keys=False)
