"""Hyperparameters per env id (RL Zoo-style YAML) and the resolved config of one run."""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

from planners.atomic import atomic_path
from planners.errors import InvalidParameterError

ALGOS = ("sac", "ppo")
VEC_ENVS = ("dummy", "subproc")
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


@dataclass(frozen=True)
class RunConfig:
    """Everything needed to rerun a training run or to rebuild its env for evaluation.

    Attributes:
        env_id: Gymnasium id.
        algo: ``"sac"`` or ``"ppo"``.
        seed: Seed of torch/numpy/random (``set_random_seed``) and of env ``i`` (seed + i).
        timesteps: Total env steps over all envs.
        n_envs: Number of vectorized envs.
        vec_env: ``"dummy"`` (one process) or ``"subproc"``.
        checkpoint_freq: Env steps between checkpoints (over all envs).
        env_kwargs: Keyword arguments of ``gym.make`` during training.
        eval_randomization: Env kwargs added by ``evaluate-push --randomize``.
        drop_penalty: Train with :class:`training.wrappers.DropPenalty` (a drop costs the
            rest of the episode).
        residual_scale: ``0``: the policy's action is applied. ``> 0``: residual RL, the
            applied action is the scripted push's plus this times the policy's
            (:mod:`training.residual`; not with ``HerReplayBuffer``).
        actor_burn_in: Env steps during which a residual policy's deterministic output is
            held at zero while the critic learns (:class:`training.callbacks.ActorBurnIn`).
        hyperparams: Keyword arguments of the algorithm (YAML values; see
            :func:`training.train.algo_kwargs` for the string-to-class mapping).
        command: The command line that produced the run.
        trained_timesteps: Env steps actually trained (set after training; fewer than
            ``timesteps`` when a wall-clock budget stopped the run).
    """

    env_id: str
    algo: str
    seed: int
    timesteps: int
    n_envs: int = 1
    vec_env: str = "dummy"
    checkpoint_freq: int = 10_000
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    eval_randomization: dict[str, Any] = field(default_factory=dict)
    drop_penalty: bool = False
    residual_scale: float = 0.0
    actor_burn_in: int = 0
    hyperparams: dict[str, Any] = field(default_factory=dict)
    command: str = ""
    trained_timesteps: int | None = None

    def __post_init__(self) -> None:
        if self.algo not in ALGOS:
            raise InvalidParameterError(f"algo must be one of {ALGOS}, got {self.algo!r}")
        if self.vec_env not in VEC_ENVS:
            raise InvalidParameterError(f"vec_env must be one of {VEC_ENVS}, got {self.vec_env!r}")
        for name in ("timesteps", "n_envs", "checkpoint_freq"):
            if int(getattr(self, name)) < 1:
                raise InvalidParameterError(f"{name} must be a positive integer")
        if int(self.seed) < 0:
            raise InvalidParameterError(f"seed must be >= 0, got {self.seed}")
        if int(self.actor_burn_in) < 0:
            raise InvalidParameterError("actor_burn_in must be >= 0")
        if self.actor_burn_in and not self.residual_scale:
            raise InvalidParameterError("actor_burn_in needs a residual run (residual_scale > 0)")
        if self.residual_scale:
            from training.residual import check_scale

            check_scale(self.residual_scale)
            if self.hyperparams.get("replay_buffer_class") == "HerReplayBuffer":
                raise InvalidParameterError(
                    "residual_scale and HerReplayBuffer do not mix: relabelling the goal "
                    "changes the scripted action the stored residual was added to"
                )

    def to_dict(self) -> dict[str, Any]:
        """Plain YAML/JSON-safe dict."""
        return copy.deepcopy(asdict(self))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunConfig:
        """Inverse of :meth:`to_dict` (unknown keys are an error)."""
        unknown = set(data) - set(cls.__dataclass_fields__)
        if unknown:
            raise InvalidParameterError(f"unknown run config keys {sorted(unknown)}")
        return cls(**copy.deepcopy(data))


def resolve(
    algo: str,
    env_id: str,
    timesteps: int,
    seed: int,
    command: str = "",
    n_envs: int | None = None,
    path: Path | None = None,
) -> RunConfig:
    """Merge the YAML entry with the command-line values into a :class:`RunConfig`."""
    entry = load_hyperparams(algo, env_id, path)
    run = {k: entry.pop(k) for k in RUN_KEYS if k in entry}
    if n_envs is not None:
        run["n_envs"] = n_envs
    return RunConfig(
        env_id=env_id,
        algo=algo,
        seed=int(seed),
        timesteps=int(timesteps),
        hyperparams=entry,
        command=command,
        **run,
    )


def env_kwargs(cfg: RunConfig) -> dict[str, Any]:
    """``gym.make`` kwargs of training (YAML lists become tuples)."""
    return _tuples(cfg.env_kwargs)


def eval_env_kwargs(cfg: RunConfig, randomize: bool = False) -> dict[str, Any]:
    """``gym.make`` kwargs of evaluation.

    The training kwargs at nominal physics (without :data:`DR_KEYS`), plus the run's
    ``eval_randomization`` with ``randomize``.
    """
    out = {k: v for k, v in cfg.env_kwargs.items() if k not in DR_KEYS}
    if randomize:
        out.update(cfg.eval_randomization)
    return _tuples(out)


def _tuples(kwargs: dict[str, Any]) -> dict[str, Any]:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in kwargs.items()}


def write_yaml(data: dict[str, Any], path: Path) -> None:
    """Write ``data`` as YAML atomically (temp file in the same folder, then ``os.replace``)."""
    with atomic_path(path, suffix=".tmp") as tmp, tmp.open("w", encoding="utf-8") as f:
        yaml.safe_dump(data, f, sort_keys=False)
