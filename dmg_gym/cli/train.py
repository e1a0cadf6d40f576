"""``dmg-gym train``: train a stable-baselines3 agent (SAC+HER or PPO) on a dmg-gym env."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    """Add the ``train`` subcommand."""
    p = subparsers.add_parser(
        "train",
        help="train an RL push policy with stable-baselines3",
        description="Train SAC (with HER) or PPO with the hyperparameters of "
        "training/configs/<algo>.yml for the env id; writes DIR/model.zip, DIR/config.yml, "
        "DIR/tb/, DIR/checkpoints/, DIR/monitor/ and DIR/learning_curve.png. "
        "Needs pip install 'dmg-gym[rl]'.",
    )
    p.add_argument("--env", default="dmg_gym/YumiPush-v0", help="registered env id")
    p.add_argument("--algo", choices=("sac", "ppo"), default="sac")
    p.add_argument("--timesteps", type=int, required=True, metavar="N", help="total env steps")
    p.add_argument("--seed", type=int, default=0, metavar="S")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="run folder")
    p.add_argument("--n-envs", type=int, default=None, metavar="K", help="override n_envs")
    p.add_argument("--config", type=Path, default=None, metavar="YML", help="hyperparameter file")
    p.add_argument("--max-minutes", type=float, default=None, metavar="M", help="wall-clock budget")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("-v", "--verbose", type=int, default=0, choices=(0, 1, 2))
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``dmg-gym train``; returns the exit code."""
    from training.config import resolve
    from training.train import train

    words = ["dmg-gym", "train", "--env", args.env, "--algo", args.algo]
    words += ["--timesteps", str(args.timesteps), "--seed", str(args.seed), "--out", str(args.out)]
    if args.n_envs is not None:
        words += ["--n-envs", str(args.n_envs)]
    if args.config is not None:
        words += ["--config", str(args.config)]
    if args.max_minutes is not None:
        words += ["--max-minutes", str(args.max_minutes)]
    command = shlex.join(words)
    cfg = resolve(args.algo, args.env, args.timesteps, args.seed, command, args.n_envs, args.config)
    path = train(
        cfg,
        args.out,
        progress_bar=not args.no_progress,
        verbose=args.verbose,
        max_minutes=args.max_minutes,
    )
    sys.stdout.write(f"model written to {path}\n")
    return 0
