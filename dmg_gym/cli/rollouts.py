"""``dmg-gym rollouts``: record DMG-expert episodes of YumiInHand-v0 as a Minari dataset."""

from __future__ import annotations

import argparse
import contextlib
import json
import signal
import sys
import threading
import warnings
from collections.abc import Iterator
from typing import Any

from dmg_gym.cli._dmg_options import add_object_options, load_object_reporting
from planners.mesh.io import MeshRepairWarning


def register(subparsers: Any) -> None:
    """Add the ``rollouts`` subcommand."""
    p = subparsers.add_parser(
        "rollouts",
        help="record DMG-expert episodes as a Minari dataset",
        description="Run the DMG expert (plan from the observed grasp, one primitive per "
        "step, replan on drift) on seeded tasks (episode i uses seed S+i) and record the "
        "episodes as a Minari dataset under $MINARI_DATASETS_PATH.",
    )
    p.add_argument("--env", default="dmg_gym/YumiInHand-v0", help="env id (default %(default)s)")
    p.add_argument("--object", default="stairs", help="built-in object, own:NAME or mesh file")
    add_object_options(p)
    p.add_argument(
        "--task",
        default=None,
        choices=("in-hand", "regrasp", "any"),
        help="task family (default any; in-hand with --pusher support)",
    )
    p.add_argument(
        "--pusher",
        default="arm",
        choices=("arm", "support"),
        help="who pushes: the second arm (default) or the fixed support in the scene, the "
        "holding arm moving against it (paper VII-B; in-hand tasks only)",
    )
    p.add_argument("--episodes", type=int, default=10, help="episodes (default %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="seed of episode 0 (default %(default)s)")
    p.add_argument(
        "--dataset-id",
        default=None,
        metavar="ID",
        help="Minari id (default dmg-gym/<object>-<task>-expert-v0)",
    )
    p.add_argument(
        "--push-policy",
        default=None,
        metavar="ZIP",
        help="model.zip of a learned push (dmg-gym train) run instead of the scripted push",
    )
    p.add_argument("--workers", type=int, default=1, help="local processes (default 1)")
    p.add_argument(
        "--ray-address",
        default=None,
        metavar="ADDR",
        help="run on Ray: 'local', 'auto' or a cluster address (needs dmg-gym[distributed])",
    )
    mode = p.add_mutually_exclusive_group()
    mode.add_argument(
        "--resume",
        action="store_true",
        help="continue the unfinished --resume run of this dataset id (same options), or "
        "start one; a --resume run that fails keeps its finished episodes for the next one "
        "(without it, a failed run leaves nothing)",
    )
    mode.add_argument("--overwrite", action="store_true", help="replace an existing dataset")
    p.add_argument(
        "--no-lookahead",
        action="store_true",
        help="the expert sends steps without dry runs of its next decisions",
    )
    p.add_argument(
        "--no-drags",
        action="store_true",
        help="pushes only: the env refuses what no push can make instead of dragging it",
    )
    p.add_argument(
        "--obs-mode",
        default="state",
        choices=("state", "rgb", "rgbd"),
        help="the env's obs_mode: rgb / rgbd also record the scene and wrist camera images "
        "(gzip-compressed in the dataset; default %(default)s)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=run)


def default_dataset_id(obj: str, task: str, pusher: str = "arm") -> str:
    """``dmg-gym/<object>-<task>-expert-v0`` (object stem, Minari-safe characters).

    With ``pusher="support"``: ``dmg-gym/<object>-<task>-support-expert-v0``.
    """
    from pathlib import Path

    stem = "".join(c if c.isalnum() else "-" for c in Path(obj).stem).strip("-") or "object"
    mode = "" if pusher == "arm" else f"{pusher}-"
    return f"dmg-gym/{stem}-{task}-{mode}expert-v0"


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM raises ``KeyboardInterrupt`` (so a killed run cleans up)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def run(args: argparse.Namespace) -> int:
    """Run ``dmg-gym rollouts``; returns the exit code.

    A run that fails after it started (an episode's error, Ctrl-C, SIGTERM) removes its
    scratch folder and the folders it made, so nothing is left, unless it was started with
    ``--resume``: then its finished episodes stay for the next ``--resume`` run.
    """
    from dmg_gym.cli import package_version
    from planners.mesh.holdable import require_holdable
    from training.rollout_card import card_markdown, dataset_card
    from training.rollout_store import (
        check_free,
        discard_scratch,
        missing_parents,
        open_scratch,
        save_episode,
        scratch_dir,
        write_dataset,
    )
    from training.rollouts import RolloutConfig, summarize, timed_collect

    if args.task is None:
        args.task = "in-hand" if args.pusher == "support" else "any"
    config = RolloutConfig(
        args.env,
        args.object,
        args.task,
        args.episodes,
        args.seed,
        args.push_policy,
        lookahead=not args.no_lookahead,
        units=args.units,
        drags=not args.no_drags,
        obs_mode=args.obs_mode,
        pusher=args.pusher,
    )
    dataset_id = args.dataset_id or default_dataset_id(args.object, args.task, args.pusher)
    check_free(dataset_id, args.overwrite)
    # Refuse an object the gripper cannot hold before any folder is made; its repair
    # warnings are printed here once as ``warning:`` lines (the envs repeat them, silenced).
    mesh, name, _ = load_object_reporting(args.object, args.units)
    require_holdable(mesh, name)
    scratch = scratch_dir(dataset_id)
    made = missing_parents(scratch.parent)
    done = open_scratch(dataset_id, config.to_dict(), args.resume)
    try:
        with sigterm_as_interrupt(), warnings.catch_warnings():
            warnings.simplefilter("ignore", MeshRepairWarning)
            recs, seconds = timed_collect(
                config,
                workers=args.workers,
                ray_address=args.ray_address,
                done=done,
                on_episode=lambda r: save_episode(scratch, r),
                progress=not args.no_progress,
            )
            summary = summarize(recs, seconds)
            card = dataset_card(dataset_id, config, summary, package_version())
            path = write_dataset(
                dataset_id,
                args.env,
                recs,
                args.overwrite,
                env_kwargs=config.env_kwargs(),
                card=card,
                card_text=card_markdown(card),
                algorithm_name=(
                    "dmg-expert" if args.push_policy is None else "dmg-expert-learned-push"
                ),
                author="dmg-gym",
                description=card_markdown(card, title=False),
            )
    except BaseException:
        if not args.resume:  # a --resume run keeps its finished episodes for the next one
            discard_scratch(dataset_id, made)
        raise
    discard_scratch(dataset_id)
    report = {
        **summary,
        "resumed_episodes": len(done),
        "dataset": {"id": dataset_id, "path": str(path)},
        "config": config.to_dict(),
    }
    if args.json:
        sys.stdout.write(json.dumps(report, indent=2) + "\n")
    else:
        f = report["failures"]
        sys.stdout.write(
            f"{report['solved']}/{report['episodes']} solved "
            f"({report['infeasible']} infeasible) in {seconds:.1f} s; failures: "
            + ", ".join(f"{k} {v}" for k, v in f.items())
            + f"\ndataset {dataset_id} at {path}\n"
        )
    return 0
