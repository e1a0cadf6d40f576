"""``dmg-gym demo``: build a built-in object's DMG, save the graph and its picture."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from dmg_gym.cli._dmg_options import build_graph, summary_lines
from planners.dmg.params import DmgParams
from planners.errors import InvalidParameterError
from planners.mesh.objects import BUILTIN_OBJECTS, describe_builtin, load_builtin


def register(subparsers: Any) -> None:
    """Add the ``demo`` subcommand."""
    parser = subparsers.add_parser(
        "demo",
        help="the paper loop on a built-in object: DMG, plan, expert in simulation, video",
        description="Build the DMG of a built-in object with default parameters and write "
        "the graph (.npz) and its picture (.png) into a folder, plan a regrasp, then let the "
        "DMG expert execute a seeded regrasp task in YumiInHand-v0 and write the video "
        "(MP4, or GIF without ffmpeg) and the expert's plan picture.",
    )
    parser.add_argument(
        "--object",
        default="two-posts",
        choices=BUILTIN_OBJECTS,
        help="built-in object (default %(default)s)",
    )
    parser.add_argument(
        "--out-dir",
        default="dmg-gym-demo",
        metavar="DIR",
        help="folder for the files, created if missing (default %(default)s)",
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed of the simulated regrasp task (default: a seed the expert solves for "
        "the object, see docs/results/expert.md)",
    )
    parser.add_argument(
        "--pusher",
        default="arm",
        choices=("arm", "support"),
        help="who pushes in the simulation step: the second arm (a regrasp task, default) "
        "or the fixed support, the holding arm moving against it (an in-hand task; paper "
        "VII-B)",
    )
    parser.add_argument(
        "--no-sim",
        action="store_true",
        help="skip the simulation step (graph, plan and pictures only)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``dmg-gym demo``; returns the exit code."""
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; read when mujoco loads
    out_dir = Path(args.out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InvalidParameterError(f"--out-dir {str(out_dir)!r} is a file; choose a folder")
    out_dir.mkdir(parents=True, exist_ok=True)
    name = args.object
    mesh = load_builtin(name)
    graph = build_graph(mesh, DmgParams(), name)

    from planners.dmg.graph_io import save_graph
    from planners.viz.dmg_plot import plot_graph

    graph_path = out_dir / f"{name}.npz"
    picture_path = out_dir / f"{name}.png"
    save_graph(graph, graph_path)
    plot_graph(graph, picture_path, mesh=mesh)
    lines = [
        f"Built the Dexterous Manipulation Graph of {name!r} ({describe_builtin(name)}).",
        *summary_lines(graph),
        f"  graph:   {graph_path}",
        f"  picture: {picture_path}",
        f"Next: dmg-gym build {name} --json --include-nodes   (every node, as JSON)",
    ]
    lines += _planning_step(graph, mesh, name, out_dir)
    if not getattr(args, "no_sim", False):
        from dmg_gym.cli._demo_sim import simulate

        lines += simulate(name, out_dir, args.seed, pusher=getattr(args, "pusher", "arm"))
    sys.stdout.write("\n".join(lines) + "\n")
    return 0


# --------------------------------------------------------------------------- planning step
#: Demo queries per object: (start X Y Z ANGLE_DEG, goal X Y Z ANGLE_DEG), mm and degrees.
#: two-posts: start on the outside of the slab (its bottom), goal deep in the gap between
#: the posts (a different DMG component: a dual-arm regrasp).
_DEMO_QUERIES: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "two-posts": ((85.0, 10.0, 0.0, 90.0), (35.0, 40.0, 20.0, 300.0)),
    "box": ((10.0, 5.0, 30.0, 90.0), (50.0, 5.0, 30.0, 90.0)),
}


def _planning_step(graph: Any, mesh: Any, name: str, out_dir: Path) -> list[str]:
    """Plan the object's demo query (if it has one) and draw the plan; report lines."""
    if name not in _DEMO_QUERIES:
        return [f"(no demo planning query for {name!r}; try: dmg-gym plan {name} --help)"]
    import math

    from planners.planning.plan import PointAngle, plan
    from planners.viz.plan_plot import plot_plan

    def query(q: tuple[float, ...]) -> PointAngle:
        return PointAngle((q[0] * 1e-3, q[1] * 1e-3, q[2] * 1e-3), math.radians(q[3]))

    from planners.planning.context import PlannerContext

    start, goal = _DEMO_QUERIES[name]
    ctx = PlannerContext(graph, mesh)
    result = plan(graph, mesh, query(start), query(goal), context=ctx)
    plan_path = out_dir / f"{name}-plan.png"
    plot_plan(ctx, result, plan_path)
    fmt = " ".join(f"{v:g}" for v in start), " ".join(f"{v:g}" for v in goal)
    return [
        f"Planned {fmt[0]} -> {fmt[1]} (mm, deg): {result.kind} "
        f"in {result.planning_time_s * 1e3:.1f} ms"
        + (f" ({result.reason})" if result.reason else ""),
        f"  plan picture: {plan_path}",
        f"Next: dmg-gym plan {name} --units mm --start {fmt[0]} --goal {fmt[1]} --json",
    ]
