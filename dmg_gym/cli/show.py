"""``dmg-gym show``: draw a DMG (from a graph file, or built from an object) to a PNG."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import trimesh

from dmg_gym.cli._dmg_options import (
    add_dmg_options,
    add_object_options,
    build_graph,
    load_object_reporting,
    params_from_args,
    summary_lines,
)
from planners.dmg.graph import DexterousManipulationGraph
from planners.errors import GraphFileError, InvalidParameterError
from planners.mesh.objects import is_builtin, load_builtin


def register(subparsers: Any) -> None:
    """Add the ``show`` subcommand."""
    parser = subparsers.add_parser(
        "show",
        help="draw a DMG to a PNG picture",
        description=(
            "Draw the DMG of a graph file (.npz) or of an object (built-in name or mesh file, "
            "built first with the DMG parameters below): the object translucent, nodes "
            "coloured by connected component, edges as lines, in two views."
        ),
    )
    parser.add_argument(
        "target", metavar="GRAPH_OR_OBJECT", help="graph file (.npz), built-in name or mesh file"
    )
    parser.add_argument("-o", "--output", metavar="PICTURE.png", required=True, help="PNG to write")
    parser.add_argument(
        "--mesh",
        metavar="PATH",
        help="mesh of a graph file built from a mesh file (default: the built-in object of "
        "that name; without either, the nodes are drawn alone)",
    )
    add_object_options(parser)
    add_dmg_options(parser)
    parser.set_defaults(func=run)


def load_graph_file(path: Path) -> DexterousManipulationGraph:
    """Load a graph file, with a clear error when it does not exist."""
    if not path.is_file():
        raise GraphFileError(f"graph file {str(path)!r} does not exist; check the path")
    from planners.dmg.graph_io import load_graph

    return load_graph(path)


def run(args: argparse.Namespace) -> int:
    """Run ``dmg-gym show``; returns the exit code."""
    output = Path(args.output)
    if output.suffix.lower() != ".png":
        raise InvalidParameterError(f"picture {str(output)!r} must end in .png")
    target = Path(args.target)
    mesh: trimesh.Trimesh | None
    if target.suffix.lower() == ".npz":
        graph = load_graph_file(target)
        if args.mesh is not None:
            mesh, _, _ = load_object_reporting(args.mesh, args.units)
        elif is_builtin(graph.object_name):
            mesh = load_builtin(graph.object_name)
        else:
            mesh = None
            sys.stderr.write(
                f"warning: {graph.object_name!r} is not a built-in object; drawing the nodes "
                "without the mesh (pass --mesh PATH to draw it)\n"
            )
        if mesh is not None:
            from planners.dmg.build import mesh_digest

            if mesh_digest(mesh) != graph.object_digest:
                sys.stderr.write(
                    "warning: the mesh drawn is not the mesh the graph was built from "
                    "(digests differ); pass the right --mesh and --units\n"
                )
    else:
        params = params_from_args(args)
        mesh, name, _ = load_object_reporting(args.target, args.units)
        graph = build_graph(mesh, params, name)

    from planners.viz.dmg_plot import plot_graph

    plot_graph(graph, output, mesh=mesh)
    sys.stdout.write("\n".join([*summary_lines(graph), f"  picture written to {output}"]) + "\n")
    return 0
