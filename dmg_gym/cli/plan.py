"""``dmg-gym plan``: plan an in-hand motion or a dual-arm regrasp between two grasps."""

from __future__ import annotations

import argparse
import json
import math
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
)
from planners.dmg.graph import DexterousManipulationGraph
from planners.errors import GraphFileError, InvalidParameterError
from planners.mesh.io import UNITS_M
from planners.planning.angle_sequence import STRATEGIES
from planners.planning.plan_types import Plan


def register(subparsers: Any) -> None:
    """Add the ``plan`` subcommand."""
    p = subparsers.add_parser(
        "plan",
        help="plan in-hand manipulation or a regrasp between two grasps",
        description="Plan from a start grasp to a goal grasp on a DMG. Points are principal "
        "fingertip contacts in the object frame (in --units); angles are finger angles in "
        "the frame of the contact's DMG component, degrees.",
    )
    p.add_argument(
        "object", metavar="GRAPH_OR_OBJECT", help="graph .npz, built-in name or mesh file"
    )
    p.add_argument(
        "--mesh", metavar="PATH", help="the mesh of a graph file of a non-built-in object"
    )
    for which in ("start", "goal"):
        p.add_argument(f"--{which}", nargs=4, type=float, metavar=("X", "Y", "Z", "ANGLE_DEG"))
        p.add_argument(f"--{which}-node", type=int, metavar="I")
        p.add_argument(f"--{which}-angle-deg", type=float, metavar="A")
    p.add_argument("--angles", choices=STRATEGIES, default="fewest-rotations")
    p.add_argument("--json", action="store_true", help="print the plan as JSON")
    p.add_argument("-o", "--output", metavar="PNG", help="draw the plan into this picture")
    add_object_options(p)
    add_dmg_options(p)
    p.set_defaults(func=run)


def _load(args: argparse.Namespace) -> tuple[DexterousManipulationGraph, trimesh.Trimesh]:
    spec = str(args.object)
    if spec.lower().endswith(".npz"):
        from planners.dmg.build import mesh_digest
        from planners.dmg.graph_io import load_graph
        from planners.mesh.objects import is_builtin, load_builtin

        graph = load_graph(spec)
        if args.mesh:
            mesh, _, _ = load_object_reporting(args.mesh, args.units)
        elif is_builtin(graph.object_name):
            mesh = load_builtin(graph.object_name)
        else:
            raise InvalidParameterError(
                f"graph {spec!r} is of object {graph.object_name!r}, which is not built in; "
                "give its mesh with --mesh PATH (rays need the mesh)"
            )
        if mesh_digest(mesh) != graph.object_digest:
            raise GraphFileError(
                f"graph file is from another object: {spec!r} does not match the mesh "
                f"{args.mesh or graph.object_name!r} (digest differs); rebuild the graph with "
                "dmg-gym build, or pass the mesh it was built from (same --units)"
            )
        return graph, mesh
    mesh, name, _ = load_object_reporting(spec, args.units)
    return build_graph(mesh, params_from_args(args), name), mesh


def _query(args: argparse.Namespace, which: str, scale: float) -> Any:
    from planners.planning.plan import NodeAngle, PointAngle

    point = getattr(args, which)
    node = getattr(args, f"{which}_node")
    angle = getattr(args, f"{which}_angle_deg")
    if (point is None) == (node is None):
        raise InvalidParameterError(
            f"give the {which} grasp either as --{which} X Y Z ANGLE_DEG or as "
            f"--{which}-node I --{which}-angle-deg A"
        )
    if point is not None:
        x, y, z, a = point
        values = (x, y, z, a)
        if not all(math.isfinite(v) for v in values):
            raise InvalidParameterError(f"--{which} needs finite numbers, got {values}")
        return PointAngle((x * scale, y * scale, z * scale), math.radians(a))
    if angle is None:
        raise InvalidParameterError(f"--{which}-node needs --{which}-angle-deg")
    return NodeAngle(int(node), math.radians(angle))


def _summary(plan: Plan) -> list[str]:
    lines = [f"plan: {plan.kind} ({plan.planning_time_s * 1e3:.1f} ms)"]
    if plan.reason:
        lines.append(f"  reason: {plan.reason}")
    if plan.kind == "in-hand":
        lines.append(f"  {len(plan.path)} waypoints, {len(plan.primitives)} primitives:")
        lines += [f"    {json.dumps(p.to_dict())}" for p in plan.primitives]
    if plan.kind == "regrasp":
        for name, g in plan.grasps.items():
            c = ", ".join(f"{v * 1e3:.1f}" for v in g.contact_m)
            lines.append(f"  {name}: contact ({c}) mm, angle {g.angle_deg:.1f} deg, node {g.node}")
        for name, s in plan.sequences.items():
            lines.append(f"  {name}: {len(s.primitives)} primitives")
    return lines


def run(args: argparse.Namespace) -> int:
    """Run ``dmg-gym plan``; exit code 0 for any plan (also infeasible), 2 on bad input."""
    from planners.planning.context import PlannerContext
    from planners.planning.plan import plan

    if args.units not in UNITS_M:
        raise InvalidParameterError(f"unknown --units {args.units!r}; use one of m, cm, mm")
    scale = UNITS_M[args.units]
    start, goal = _query(args, "start", scale), _query(args, "goal", scale)
    graph, mesh = _load(args)
    ctx = PlannerContext(graph, mesh)
    result = plan(graph, mesh, start, goal, args.angles, context=ctx)
    if args.output:
        from planners.viz.plan_plot import plot_plan

        plot_plan(ctx, result, Path(args.output))
    if args.json:
        sys.stdout.write(json.dumps(result.to_dict(), indent=2) + "\n")
    else:
        sys.stdout.write("\n".join(_summary(result)) + "\n")
    return 0
