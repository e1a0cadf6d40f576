"""``dmg-gym build``: build the DMG of an object, print a summary or JSON, save the graph."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from dmg_gym.cli._dmg_options import (
    add_dmg_options,
    add_object_options,
    build_graph,
    graph_report,
    load_object_reporting,
    params_from_args,
    summary_lines,
)
from planners.errors import InvalidParameterError
from planners.mesh.io import mesh_report
from planners.mesh.objects import BUILTIN_OBJECTS


def register(subparsers: Any) -> None:
    """Add the ``build`` subcommand."""
    parser = subparsers.add_parser(
        "build",
        help="build the Dexterous Manipulation Graph of an object",
        description=(
            "Build the DMG of a built-in object "
            f"({', '.join(BUILTIN_OBJECTS)}), of one of the project's own objects "
            "(own:NAME, e.g. own:l-extrusion-1) or of a mesh file (STL, OBJ, PLY, OFF, GLB)."
        ),
    )
    parser.add_argument(
        "object", metavar="OBJECT", help="built-in object name, own:NAME or mesh file"
    )
    add_object_options(parser)
    add_dmg_options(parser)
    parser.add_argument("-o", "--output", metavar="GRAPH.npz", help="save the graph to this file")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--include-nodes", action="store_true", help="with --json: list every node")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``dmg-gym build``; returns the exit code."""
    params = params_from_args(args)  # validate options before any work
    output = None if args.output is None else Path(args.output)
    if output is not None:
        if output.suffix != ".npz":
            raise InvalidParameterError(
                f"graph file {str(output)!r} must end in .npz; e.g. -o {output.stem}.npz"
            )
        if not output.parent.is_dir():
            raise InvalidParameterError(
                f"folder {str(output.parent)!r} of -o does not exist; create it first"
            )
    if args.include_nodes and not args.json:
        raise InvalidParameterError("--include-nodes needs --json")
    mesh, name, warnings = load_object_reporting(args.object, args.units)
    graph = build_graph(mesh, params, name)
    if output is not None:
        from planners.dmg.graph_io import save_graph

        save_graph(graph, output)
    if args.json:
        report = graph_report(graph, include_nodes=args.include_nodes)
        report["mesh"] = mesh_report(mesh)
        report["warnings"] = warnings
        report["graph_file"] = None if output is None else str(output)
        sys.stdout.write(json.dumps(report) + "\n")
    else:
        lines = summary_lines(graph)
        if output is not None:
            lines.append(f"  graph written to {output}")
        sys.stdout.write("\n".join(lines) + "\n")
    return 0
