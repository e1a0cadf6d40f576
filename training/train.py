"""Train a stable-baselines3 agent on a dmg-gym env: seeded vec envs, logs, checkpoints, model."""

from __future__ import annotations

import dataclasses
import sys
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
#: Replay buffer beside a run's final model (``--resume DIR/model.zip`` reads it).
BUFFER_NAME = "replay_buffer.pkl"
#: Wall time and steps/s of each training segment of a run folder.
TIMING_NAME = "train_log.json"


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


def make_env(
    cfg: RunConfig, monitor_dir: Path | None, seed: int | None = None, append: bool = False
) -> Any:
    """Seeded, monitored vec env of the run (env ``i`` reset with ``seed + i``).

    The monitor logs the env's own rewards; :class:`~training.residual.ResidualPush`
    (``cfg.residual_scale``) and :class:`DropPenalty` (``cfg.drop_penalty``) wrap outside
    it, so only the learner sees the residual actions and the drop cost.

    Args:
        cfg: The run.
        monitor_dir: Folder of the monitor CSVs (``None``: no files).
        seed: Seed of env 0 (default ``cfg.seed``; a resumed run passes another so that it
            does not replay the first goals).
        append: A resumed run: its monitor files go to ``monitor_dir/resumed_<seed>/``
            (the first segment's stay; :func:`training.plot_curve.read_monitors` merges
            them in wall-time order).
    """
    env_util = require("stable_baselines3.common.env_util")
    vec = require("stable_baselines3.common.vec_env")
    import dmg_gym  # noqa: F401  (registers the ids)

    env_seed = cfg.seed if seed is None else int(seed)
    if append and monitor_dir is not None:
        monitor_dir = monitor_dir / f"resumed_{env_seed}"
    return env_util.make_vec_env(
        cfg.env_id,
        n_envs=cfg.n_envs,
        seed=env_seed,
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


def save_snapshot(model: Any, path: Path) -> None:
    """:func:`save_model_atomic` of a model mid-run, its run config at the steps done.

    The stored run config's ``trained_timesteps`` is set to ``model.num_timesteps``, so
    ``evaluate-push`` reports a checkpoint's own step count, not the run's target.
    """
    record = getattr(model, CONFIG_ATTR, None)
    if isinstance(record, dict):
        setattr(model, CONFIG_ATTR, {**record, "trained_timesteps": int(model.num_timesteps)})
    try:
        save_model_atomic(model, path)
    finally:
        if isinstance(record, dict):
            setattr(model, CONFIG_ATTR, record)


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


def save_buffer_atomic(model: Any, path: Path) -> None:
    """``model.save_replay_buffer`` to a temp ``.pkl`` in the same folder, then ``os.replace``."""
    with atomic_path(path, suffix=".tmp.pkl") as tmp:
        model.save_replay_buffer(tmp)


def buffer_path(checkpoint: Path, steps: int, prefix: str) -> Path:
    """The replay buffer file saved with a checkpoint of ``steps`` env steps.

    ``<folder>/<prefix>_replay_buffer_<steps>_steps.pkl`` beside a checkpoint
    (:class:`training.callbacks.CheckpointWithBuffer`), or ``<folder>/replay_buffer.pkl``
    beside a run's final ``model.zip``.
    """
    if checkpoint.name == MODEL_NAME:
        return checkpoint.parent / BUFFER_NAME
    return checkpoint.parent / f"{prefix}_replay_buffer_{steps}_steps.pkl"


def _with_demos(cfg: RunConfig, kwargs: dict[str, Any]) -> dict[str, Any]:
    """``kwargs`` with the demo replay buffer of ``cfg.demos`` (loaded and checked now)."""
    if not cfg.demos:
        return kwargs
    import gymnasium as gym

    import dmg_gym  # noqa: F401  (registers the ids)
    from training.demos import demo_buffer_kwargs, load_transitions

    limit = gym.spec(cfg.env_id).max_episode_steps or 100
    bkw = demo_buffer_kwargs(cfg, limit)
    load_transitions(cfg.demos, bkw["gamma"], bkw["drop_penalty"], limit)  # fails early
    buffer_cls = require("training.demo_buffer").DemoReplayBuffer
    return {**kwargs, "replay_buffer_class": buffer_cls, "replay_buffer_kwargs": bkw}


def _callbacks(cfg: RunConfig, out: Path, kwargs: dict[str, Any], max_minutes: float | None) -> Any:
    """The run's callbacks: checkpoints (with the buffer), burn-in, demos, selection, budget."""
    cb = require("training.callbacks")
    cbs: list[Any] = [cb.CheckpointWithBuffer(cfg.checkpoint_freq, out / "checkpoints", cfg.algo)]
    if cfg.actor_burn_in:
        cbs.append(cb.ActorBurnIn(cfg.actor_burn_in))
    if cfg.demos and (cfg.bc_steps or cfg.critic_warmup):
        batch = int(kwargs.get("batch_size", 256))
        cbs.append(cb.DemoStart(cfg.bc_steps, cfg.critic_warmup, batch, cfg.bc_log_std))
    if cfg.actor_freeze:
        cbs.append(cb.ActorFreeze(cfg.actor_freeze))
    if cfg.demos and cfg.actor_update == "awac":
        batch = int(kwargs.get("batch_size", 256))
        cbs.append(cb.DemoRegularizer(cfg.awac_temperature, batch, "awac"))
    elif cfg.demos and cfg.bc_weight:
        batch = round(int(kwargs.get("batch_size", 256)) * cfg.demo_fraction)
        cbs.append(cb.DemoRegularizer(cfg.bc_weight, max(batch, 1)))
    if cfg.eval_freq:
        cbs.append(cb.HeldOutEval(cfg, out))
    if max_minutes is not None:
        cbs.append(cb.WallClockLimit(60.0 * max_minutes))
    return require("stable_baselines3.common.callbacks").CallbackList(cbs)


def _append_timing(out: Path, start_steps: int, end_steps: int, seconds: float) -> None:
    """Append one training segment (steps, wall seconds, steps/s) to ``out/train_log.json``."""
    import json

    path = out / TIMING_NAME
    log = json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {"segments": []}
    steps = end_steps - start_steps
    log["segments"].append(
        {
            "start_steps": start_steps,
            "end_steps": end_steps,
            "seconds": round(seconds, 1),
            "steps_per_s": round(steps / seconds, 2) if seconds > 0 else None,
        }
    )
    with atomic_path(path, suffix=".tmp") as tmp:
        tmp.write_text(json.dumps(log, indent=1) + "\n", encoding="utf-8")


def _load_checkpoint(cfg: RunConfig, resume: Path, env: Any, out: Path) -> Any:
    """The model of checkpoint ``resume`` on ``env``, with its saved replay buffer."""
    model = algo_class(cfg.algo).load(
        resume, env=env, device="cpu", tensorboard_log=str(out / "tb")
    )
    if cfg.algo == "sac":
        buf = buffer_path(resume, int(model.num_timesteps), cfg.algo)
        if not buf.is_file():
            raise InvalidParameterError(
                f"--resume {str(resume)!r}: its replay buffer {str(buf)!r} is missing "
                "(only the newest checkpoint of a run keeps one)"
            )
        model.load_replay_buffer(buf)
    return model


def train(
    cfg: RunConfig,
    out: Path,
    progress_bar: bool = True,
    verbose: int = 0,
    max_minutes: float | None = None,
    resume: Path | None = None,
) -> Path:
    """Train ``cfg`` and write the run folder.

    Writes ``out/config.yml`` (the resolved :class:`RunConfig`), ``out/tb/`` (TensorBoard),
    ``out/checkpoints/`` (models, and the newest replay buffer), ``out/monitor/<i>.monitor.csv``
    (a resumed segment's in ``out/monitor/resumed_<seed>/``),
    ``out/model.zip`` (with the run config stored in the model data), ``out/replay_buffer.pkl``
    (SAC), ``out/train_log.json`` (wall time and steps/s of each segment),
    ``out/learning_curve.png`` and, with ``cfg.eval_freq``, ``out/selection.csv``,
    ``out/selection/`` and ``out/best_model.zip`` (:class:`training.callbacks.HeldOutEval`).

    Args:
        cfg: The run.
        out: Run folder (created with its parents as needed).
        progress_bar: Show SB3's tqdm/rich progress bar.
        verbose: SB3 verbosity.
        max_minutes: Wall-clock budget of ``learn``; when it runs out, training stops early
            and the model is saved (``config.yml`` then records ``trained_timesteps``).
            An interrupt (Ctrl-C; SIGTERM under ``dmg-gym train``) stops it the same way.
        resume: A checkpoint (or ``model.zip``) of this run to continue from: its model,
            replay buffer and step count; training runs on to ``cfg.timesteps`` env steps,
            the envs reset from seed ``cfg.seed + steps so far``.

    Returns:
        Path of the saved model.
    """
    import time

    utils = require("stable_baselines3.common.utils")
    if max_minutes is not None and not max_minutes > 0:
        raise InvalidParameterError(f"--max-minutes must be positive, got {max_minutes}")
    if resume is not None and not resume.is_file():
        raise InvalidParameterError(f"--resume {str(resume)!r} is not a file")
    kwargs = _with_demos(cfg, algo_kwargs(cfg))  # validates before creating folders and envs
    make_run_folder(out)
    write_yaml(cfg.to_dict(), out / CONFIG_NAME)
    require("torch").set_num_threads(1)
    done = 0
    if resume is not None:
        done = int(require("training.evaluate").load_run(resume)[0].num_timesteps)
        if done >= cfg.timesteps:
            raise InvalidParameterError(
                f"--resume: the checkpoint has {done} steps, --timesteps {cfg.timesteps} "
                "is not more"
            )
    utils.set_random_seed(cfg.seed + done)
    env = make_env(cfg, out / "monitor", seed=cfg.seed + done, append=resume is not None)
    try:
        if resume is not None:
            model = _load_checkpoint(cfg, resume, env, out)
        else:
            policy = kwargs.pop("policy")
            model = algo_class(cfg.algo)(
                policy,
                env,
                seed=cfg.seed,
                tensorboard_log=str(out / "tb"),
                verbose=verbose,
                **kwargs,
            )
            if cfg.residual_scale:
                zero_action_head(model)
        setattr(model, CONFIG_ATTR, cfg.to_dict())
        start = time.monotonic()
        try:
            model.learn(
                cfg.timesteps - done,
                callback=_callbacks(cfg, out, kwargs, max_minutes),
                progress_bar=progress_bar,
                tb_log_name=cfg.algo,
                reset_num_timesteps=resume is None,
            )
        except KeyboardInterrupt:  # Ctrl-C (dmg-gym train: SIGTERM too): stop, save the run
            sys.stderr.write(f"interrupted at {model.num_timesteps} steps; saving the run\n")
        _append_timing(out, done, int(model.num_timesteps), time.monotonic() - start)
        record = dataclasses.replace(cfg, trained_timesteps=int(model.num_timesteps)).to_dict()
        setattr(model, CONFIG_ATTR, record)
        path = out / MODEL_NAME
        save_model_atomic(model, path)
        if getattr(model, "replay_buffer", None) is not None:
            save_buffer_atomic(model, out / BUFFER_NAME)
        write_yaml(record, out / CONFIG_NAME)
    finally:
        env.close()
    from training.plot_curve import plot_learning_curve

    plot_learning_curve(
        out / "monitor", out / "learning_curve.png", title=f"{cfg.algo} {cfg.env_id}"
    )
    return path
