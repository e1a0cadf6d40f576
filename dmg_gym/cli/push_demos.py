"""``dmg-gym collect-push-demos``: scripted-push episodes on YumiPush-v0 as a Minari dataset."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from planners.errors import InvalidParameterError

#: Env id of the demonstrations.
PUSH_ENV = "dmg_gym/YumiPush-v0"
#: Hyperparameter file whose YumiPush-v0 ``env_kwargs`` the demonstrations use by default.
DEFAULT_CONFIG = "sac_demos.yml"


def register(subparsers: Any) -> None:
    """Add the ``collect-push-demos`` subcommand."""
    p = subparsers.add_parser(
        "collect-push-demos",
        help="record scripted-push episodes of YumiPush-v0 as a Minari dataset",
        description="Run the scripted push (paper eqs. 12-13) for N episodes (episode i from "
        "reset seed S+i) of YumiPush-v0 with the env_kwargs of a training config's entry "
        f"(default training/configs/{DEFAULT_CONFIG}), so the demonstrations are of the env "
        "the agent trains on, and write them as a Minari dataset for dmg-gym train "
        "--demos. Needs pip install 'dmg-gym[data]'.",
    )
    p.add_argument("--dataset-id", required=True, metavar="ID", help="Minari id, name-v<N>")
    p.add_argument("--episodes", type=int, default=200, metavar="N")
    p.add_argument("--seed", type=int, default=0, metavar="S")
    p.add_argument("--config", type=Path, default=None, metavar="YML", help="training config")
    p.add_argument(
        "--task", default=None, metavar="NAME", help="task of the env (default: the config's)"
    )
    p.add_argument(
        "--env-kwargs",
        default=None,
        metavar="JSON",
        help='JSON object of gym.make kwargs replacing the config\'s, e.g. \'{"layout": "side"}\'',
    )
    p.add_argument("--overwrite", action="store_true", help="replace an existing dataset")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=run)


def env_kwargs_of(config: Path | None, task: str | None, extra: str | None) -> dict[str, Any]:
    """The demos' ``gym.make`` kwargs: the config's, then ``--task``, then ``--env-kwargs``.

    Raises:
        InvalidParameterError: ``--env-kwargs`` is not a JSON object, or ``--task`` unknown.
    """
    from dmg_gym.cli.train import check_overrides
    from training.config import CONFIG_DIR, as_tuples, load_hyperparams

    entry = load_hyperparams("sac", PUSH_ENV, config or CONFIG_DIR / DEFAULT_CONFIG)
    kwargs = dict(entry.get("env_kwargs") or {})
    kwargs.update(check_overrides(PUSH_ENV, None, task))
    if extra is not None:
        try:
            more = json.loads(extra)
        except json.JSONDecodeError as exc:
            raise InvalidParameterError(f"--env-kwargs is not JSON ({exc.msg})") from exc
        if not isinstance(more, dict):
            raise InvalidParameterError("--env-kwargs must be a JSON object")
        kwargs.update(more)
    return as_tuples(kwargs)


def run(args: argparse.Namespace) -> int:
    """Run ``dmg-gym collect-push-demos``; returns the exit code."""
    from training.demos import collect_push_demos
    from training.rollout_store import dataset_dir

    dataset_dir(args.dataset_id)  # a malformed id fails before any episode
    kwargs = env_kwargs_of(args.config, args.task, args.env_kwargs)
    try:
        summary = collect_push_demos(
            args.dataset_id, args.episodes, args.seed, kwargs, overwrite=args.overwrite
        )
    except TypeError as exc:  # an unknown env kwarg
        raise InvalidParameterError(f"YumiPush-v0 does not take these kwargs: {exc}") from exc
    if args.json:
        sys.stdout.write(json.dumps(summary) + "\n")
    else:
        sys.stdout.write(
            f"{summary['episodes']} episodes ({summary['steps']} steps, success "
            f"{summary['success_rate']:.2f}, {summary['drops']} drops) written to "
            f"{summary['path']}\n"
        )
    return 0
