"""``dmg-gym evaluate-push``: a learned push policy vs the scripted push on the same goals."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

_ROWS = (
    ("success_rate", "success rate", "{:.2f}"),
    ("mean_final_error_mm", "mean final error (mm)", "{:.2f}"),
    ("median_final_error_mm", "median final error (mm)", "{:.2f}"),
    ("mean_final_error_deg", "mean final error (deg)", "{:.2f}"),
    ("mean_steps", "mean steps", "{:.1f}"),
    ("drops", "drops", "{}"),
    ("sim_unstable", "sim diverged", "{}"),
)


def register(subparsers: Any) -> None:
    """Add the ``evaluate-push`` subcommand."""
    p = subparsers.add_parser(
        "evaluate-push",
        help="compare a learned push policy with the scripted push",
        description="Run the model and the scripted push (paper eqs. 12-13) on the same "
        "seeded goals (episode i from reset seed S+i) of the env the model was trained on. "
        "Needs pip install 'dmg-gym[rl]'.",
    )
    p.add_argument("--model", type=Path, required=True, metavar="ZIP", help="model.zip")
    p.add_argument("--episodes", type=int, default=50, metavar="N")
    p.add_argument("--seed", type=int, default=0, metavar="S")
    p.add_argument(
        "--randomize", action="store_true", help="friction/mass/camera-noise randomization"
    )
    p.add_argument(
        "--hold-at-goal",
        action="store_true",
        help="also evaluate the learned policy with the scripted push's stopping rule",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``dmg-gym evaluate-push``; returns the exit code."""
    from training.evaluate import evaluate_push

    report = evaluate_push(
        args.model, args.episodes, args.seed, args.randomize, hold=args.hold_at_goal
    )
    if args.json:
        sys.stdout.write(json.dumps(report) + "\n")
        return 0
    lines = [
        f"{report['env_id']} {report['env_kwargs']} seeds {report['seeds'][0]}-"
        f"{report['seeds'][1]}",
    ]
    who = [p for p in ("learned", "learned_hold", "scripted") if p in report]
    lines.append(f"{'':26}" + "".join(f"{w:>14}" for w in who))
    for key, label, fmt in _ROWS:
        lines.append(f"{label:26}" + "".join(f"{fmt.format(report[w][key]):>14}" for w in who))
    sys.stdout.write("\n".join(lines) + "\n")
    return 0
