"""``dmg-gym train``: train a stable-baselines3 agent (SAC+HER or PPO) on a dmg-gym env."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any

from planners.errors import InvalidParameterError, UnknownObjectError


def register(subparsers: Any) -> None:
    """Add the ``train`` subcommand."""
    p = subparsers.add_parser(
        "train",
        help="train an RL push policy with stable-baselines3",
        description="Train SAC (with HER) or PPO with the hyperparameters of "
        "training/configs/<algo>.yml for the env id; writes DIR/model.zip, DIR/config.yml, "
        "DIR/tb/, DIR/checkpoints/, DIR/monitor/ and DIR/learning_curve.png (DIR and its "
        "parents are created as needed). --object and --task override the env_kwargs of "
        "the YAML entry. Needs pip install 'dmg-gym[rl]'.",
    )
    p.add_argument("--env", default="dmg_gym/YumiPush-v0", help="registered env id")
    p.add_argument("--algo", choices=("sac", "ppo"), default="sac")
    p.add_argument(
        "--timesteps",
        type=int,
        required=True,
        metavar="N",
        help="total env steps (with --resume: the new total, counting the steps done)",
    )
    p.add_argument("--seed", type=int, default=0, metavar="S")
    p.add_argument(
        "--object",
        default=None,
        metavar="NAME",
        help="object of the env: built-in name, own:NAME or mesh file (default: the YAML's)",
    )
    p.add_argument(
        "--task", default=None, metavar="NAME", help="task of the env (default: the YAML's)"
    )
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="run folder")
    p.add_argument("--n-envs", type=int, default=None, metavar="K", help="override n_envs")
    p.add_argument("--config", type=Path, default=None, metavar="YML", help="hyperparameter file")
    p.add_argument("--max-minutes", type=float, default=None, metavar="M", help="wall-clock budget")
    p.add_argument(
        "--demos",
        default=None,
        metavar="DATASET_ID",
        help="Minari dataset of push demonstrations (dmg-gym collect-push-demos) that seeds "
        "SAC's replay buffer: demo_fraction of each batch comes from it (default: the "
        "YAML's demos key)",
    )
    p.add_argument(
        "--resume",
        type=Path,
        default=None,
        metavar="CHECKPOINT",
        help="continue a run from DIR/checkpoints/<algo>_<N>_steps.zip (or DIR/model.zip) "
        "with its replay buffer and step count; the run config is the checkpoint's "
        "(--config/--object/--task/--demos/--n-envs/--env/--algo are not taken)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("-v", "--verbose", type=int, default=0, choices=(0, 1, 2))
    p.set_defaults(func=run)


def env_tasks(env_id: str) -> tuple[str, ...] | None:
    """The task names of a dmg-gym env id (``None`` for other envs: not checked here)."""
    if env_id.startswith("dmg_gym/YumiPush"):
        from dmg_gym.envs.push.task import TASKS

        return TASKS
    if env_id.startswith("dmg_gym/YumiInHand"):
        from dmg_gym.envs.inhand.goals import FAMILIES

        return FAMILIES
    return None


def check_overrides(env_id: str, obj: str | None, task: str | None) -> dict[str, str]:
    """``gym.make`` overrides of ``--object`` / ``--task``, checked before any folder exists.

    Raises:
        UnknownObjectError: ``obj`` is neither built-in, ``own:NAME`` nor a file.
        InvalidParameterError: ``task`` is not a task of ``env_id``.
    """
    out: dict[str, str] = {}
    if obj is not None:
        from planners.mesh.objects import BUILTIN_OBJECTS, is_builtin
        from planners.mesh.procedural import OWN_PREFIX, is_own, own_objects

        own = is_own(obj) and obj[len(OWN_PREFIX) :] in own_objects()
        if not (is_builtin(obj) or own or Path(obj).is_file()):
            raise UnknownObjectError(
                f"--object {obj!r} is neither a built-in object ({', '.join(BUILTIN_OBJECTS)}), "
                "an own object (own:NAME, see `dmg-gym objects`) nor a mesh file"
            )
        out["object"] = obj
    if task is not None:
        tasks = env_tasks(env_id)
        if tasks is not None and task not in tasks:
            raise InvalidParameterError(
                f"--task must be one of {', '.join(tasks)} for {env_id}, got {task!r}"
            )
        out["task"] = task
    return out


def _resumed_config(args: argparse.Namespace, command: str) -> Any:
    """The run config of ``--resume``: the checkpoint's, with the new timesteps and command."""
    import dataclasses

    from training.evaluate import load_run

    taken = [
        f"--{name.replace('_', '-')}"
        for name in ("config", "object", "task", "demos", "n_envs")
        if getattr(args, name) is not None
    ]
    if taken:
        raise InvalidParameterError(
            f"--resume takes the checkpoint's run config; drop {', '.join(taken)}"
        )
    cfg = load_run(args.resume)[1]
    return dataclasses.replace(
        cfg, timesteps=int(args.timesteps), command=command, trained_timesteps=None
    )


def run(args: argparse.Namespace) -> int:
    """Run ``dmg-gym train``; returns the exit code."""
    from training.config import resolve

    if args.resume is not None:
        words = ["dmg-gym", "train", "--resume", str(args.resume), "--out", str(args.out)]
        words += ["--timesteps", str(args.timesteps)]
        if args.max_minutes is not None:
            words += ["--max-minutes", str(args.max_minutes)]
        return _train(args, _resumed_config(args, shlex.join(words)))
    overrides = check_overrides(args.env, args.object, args.task)
    words = ["dmg-gym", "train", "--env", args.env, "--algo", args.algo]
    words += ["--timesteps", str(args.timesteps), "--seed", str(args.seed), "--out", str(args.out)]
    for key, value in overrides.items():
        words += [f"--{key}", value]
    if args.n_envs is not None:
        words += ["--n-envs", str(args.n_envs)]
    if args.config is not None:
        words += ["--config", str(args.config)]
    if args.demos is not None:
        words += ["--demos", args.demos]
    if args.max_minutes is not None:
        words += ["--max-minutes", str(args.max_minutes)]
    command = shlex.join(words)
    cfg = resolve(
        args.algo,
        args.env,
        args.timesteps,
        args.seed,
        command,
        args.n_envs,
        args.config,
        env_overrides=overrides,
        demos=args.demos,
    )
    return _train(args, cfg)


def _train(args: argparse.Namespace, cfg: Any) -> int:
    """Train ``cfg`` with the command line's output options; report the model path."""
    from dmg_gym.cli.rollouts import sigterm_as_interrupt
    from training.train import train

    with sigterm_as_interrupt():  # a killed run stops as at its budget and saves
        path = train(
            cfg,
            args.out,
            progress_bar=not args.no_progress,
            verbose=args.verbose,
            max_minutes=args.max_minutes,
            resume=args.resume,
        )
    sys.stdout.write(f"model written to {path}\n")
    return 0
