"""Train a stable-baselines3 agent on a dmg-gym env: seeded vec envs, logs, checkpoints, model."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dmg_gym.policies.run_config import CONFIG_ATTR, CONFIG_NAME
from planners.atomic import atomic_path
from planners.errors import InvalidParameterError
from training.config import RunConfig, env_kwargs, write_yaml
from training.deps import algo_class, require
from training.wrappers import DropPenalty

if TYPE_CHECKING:
    import gymnasium as gym

MODEL_NAME = "model.zip"


def algo_kwargs(cfg: RunConfig) -> dict[str, Any]:
    """Algorithm constructor kwargs from the YAML values (class names resolved)."""
    kw = dict(cfg.hyperparams)
    if kw.get("replay_buffer_class") == "HerReplayBuffer":
        kw["replay_buffer_class"] = require("stable_baselines3").HerReplayBuffer
    elif "replay_buffer_class" in kw:
        raise InvalidParameterError(
            f"replay_buffer_class {kw['replay_buffer_class']!r} is unknown; use HerReplayBuffer"
        )
    pk = dict(kw.get("policy_kwargs") or {})
    if pk.get("features_extractor_class") == "ScaledDictExtractor":
        pk["features_extractor_class"] = require("training.features").ScaledDictExtractor
    kw["policy_kwargs"] = pk
    return kw


def _training_wrappers(
    env: gym.Env[Any, Any], residual_scale: float, drop_penalty: bool, gamma: float
) -> gym.Env[Any, Any]:
    """:class:`~training.residual.ResidualPush` and/or :class:`DropPenalty` around ``env``."""
    if residual_scale:
        from training.residual import ResidualPush

        env = ResidualPush(env, residual_scale)
    if drop_penalty:
        env = DropPenalty(env, gamma)
    return env


def make_env(cfg: RunConfig, monitor_dir: Path | None) -> Any:
    """Seeded, monitored vec env of the run (env ``i`` reset with ``seed + i``).

    The monitor logs the env's own rewards; :class:`~training.residual.ResidualPush`
    (``cfg.residual_scale``) and :class:`DropPenalty` (``cfg.drop_penalty``) wrap outside
    it, so only the learner sees the residual actions and the drop cost.
    """
    env_util = require("stable_baselines3.common.env_util")
    vec = require("stable_baselines3.common.vec_env")
    import dmg_gym  # noqa: F401  (registers the ids)

    return env_util.make_vec_env(
        cfg.env_id,
        n_envs=cfg.n_envs,
        seed=cfg.seed,
        monitor_dir=None if monitor_dir is None else str(monitor_dir),
        monitor_kwargs={"info_keywords": ("is_success",)},
        env_kwargs={"render_mode": None, **env_kwargs(cfg)},
        vec_env_cls=vec.SubprocVecEnv if cfg.vec_env == "subproc" else vec.DummyVecEnv,
        wrapper_class=_training_wrappers,
        wrapper_kwargs={
            "residual_scale": float(cfg.residual_scale),
            "drop_penalty": bool(cfg.drop_penalty),
            "gamma": float(cfg.hyperparams.get("gamma", 0.99)),
        },
    )


def zero_action_head(model: Any) -> None:
    """Zero the last layer of the policy's action mean (SAC ``actor.mu``, PPO ``action_net``).

    A residual run then starts as the scripted push exactly (deterministic residual 0) and
    only moves away from it where the critic finds a better action.
    """
    actor = getattr(model, "actor", None)
    head = getattr(actor, "mu", None) if actor is not None else None
    if head is None:
        head = getattr(model.policy, "action_net", None)
    if head is None:
        raise InvalidParameterError(f"no action head to zero in {type(model).__name__}")
    torch = require("torch")
    with torch.no_grad():
        head.weight.zero_()
        head.bias.zero_()


def save_model_atomic(model: Any, path: Path) -> None:
    """``model.save`` to a temp ``.zip`` in the same folder, then ``os.replace``."""
    with atomic_path(path, suffix=".tmp.zip") as tmp:  # SB3 appends .zip to other names
        model.save(tmp)


def make_run_folder(out: Path) -> None:
    """Create the run folder ``out`` and its missing parents.

    Raises:
        InvalidParameterError: ``out`` or one of its parents is a file, or the folder
            cannot be created (permissions).
    """
    try:
        out.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError) as exc:
        raise InvalidParameterError(
            f"--out {str(out)!r} cannot be a folder: {str(exc.filename)!r} is a file; "
            "choose another --out"
        ) from exc
    except OSError as exc:
        raise InvalidParameterError(
            f"cannot create the --out folder {str(out)!r}: {exc.strerror}"
        ) from exc


def train(
    cfg: RunConfig,
    out: Path,
    progress_bar: bool = True,
    verbose: int = 0,
    max_minutes: float | None = None,
) -> Path:
    """Train ``cfg`` and write the run folder.

    Writes ``out/config.yml`` (the resolved :class:`RunConfig`), ``out/tb/`` (TensorBoard),
    ``out/checkpoints/``, ``out/monitor/<i>.monitor.csv``, ``out/model.zip`` (with the run
    config stored in the model data) and ``out/learning_curve.png``.

    Args:
        cfg: The run.
        out: Run folder (created with its parents as needed).
        progress_bar: Show SB3's tqdm/rich progress bar.
        verbose: SB3 verbosity.
        max_minutes: Wall-clock budget of ``learn``; when it runs out, training stops early
            and the model is saved (``config.yml`` then records ``trained_timesteps``).

    Returns:
        Path of the saved model.
    """
    utils = require("stable_baselines3.common.utils")
    callbacks = require("stable_baselines3.common.callbacks")
    if max_minutes is not None and not max_minutes > 0:
        raise InvalidParameterError(f"--max-minutes must be positive, got {max_minutes}")
    kwargs = algo_kwargs(cfg)  # validates names before creating folders and envs
    make_run_folder(out)
    write_yaml(cfg.to_dict(), out / CONFIG_NAME)
    utils.set_random_seed(cfg.seed)
    require("torch").set_num_threads(1)
    env = make_env(cfg, out / "monitor")
    try:
        policy = kwargs.pop("policy")
        model = algo_class(cfg.algo)(
            policy, env, seed=cfg.seed, tensorboard_log=str(out / "tb"), verbose=verbose, **kwargs
        )
        setattr(model, CONFIG_ATTR, cfg.to_dict())
        if cfg.residual_scale:
            zero_action_head(model)
        ckpt = callbacks.CheckpointCallback(
            save_freq=max(cfg.checkpoint_freq // cfg.n_envs, 1),
            save_path=str(out / "checkpoints"),
            name_prefix=cfg.algo,
        )
        cbs = [ckpt]
        if cfg.actor_burn_in:
            cbs.append(require("training.callbacks").ActorBurnIn(cfg.actor_burn_in))
        if max_minutes is not None:
            cbs.append(require("training.callbacks").WallClockLimit(60.0 * max_minutes))
        model.learn(
            cfg.timesteps,
            callback=callbacks.CallbackList(cbs),
            progress_bar=progress_bar,
            tb_log_name=cfg.algo,
        )
        record = dataclasses.replace(cfg, trained_timesteps=int(model.num_timesteps)).to_dict()
        setattr(model, CONFIG_ATTR, record)
        path = out / MODEL_NAME
        save_model_atomic(model, path)
        write_yaml(record, out / CONFIG_NAME)
    finally:
        env.close()
    from training.plot_curve import plot_learning_curve

    plot_learning_curve(
        out / "monitor", out / "learning_curve.png", title=f"{cfg.algo} {cfg.env_id}"
    )
    return path
