"""``dmg-gym demo``: build a built-in object's DMG, save the graph and its picture."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from dmg_gym.cli._dmg_options import build_graph, summary_lines
from planners.errors import InvalidParameterError
from planners.objects import BUILTIN_OBJECTS, describe_builtin, load_builtin
from planners.params import DmgParams


def register(subparsers: Any) -> None:
    """Add the ``demo`` subcommand."""
    parser = subparsers.add_parser(
        "demo",
        help="build the DMG of a built-in object and draw it (takes seconds)",
        description="Build the DMG of a built-in object with default parameters and write "
        "the graph (.npz) and its picture (.png) into a folder.",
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
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``dmg-gym demo``; returns the exit code."""
    out_dir = Path(args.out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InvalidParameterError(f"--out-dir {str(out_dir)!r} is a file; choose a folder")
    out_dir.mkdir(parents=True, exist_ok=True)
    name = args.object
    mesh = load_builtin(name)
    graph = build_graph(mesh, DmgParams(), name)

    from planners.graph_io import save_graph
    from planners.plot import plot_graph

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
    sys.stdout.write("\n".join(lines) + "\n")
    return 0
