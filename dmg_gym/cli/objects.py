"""``dmg-gym objects``: the built-in and own objects with their size, volume and mass."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from planners.errors import UnknownObjectError
from planners.mesh.objects import BUILTIN_OBJECTS
from planners.mesh.procedural import OWN_PREFIX, own_objects


def register(subparsers: Any) -> None:
    """Add the ``objects`` subcommand."""
    p = subparsers.add_parser(
        "objects",
        help="list the built-in and own objects with their sizes",
        description="List the built-in objects and the project's own set (own:NAME) with "
        "their bounding-box size (mm), volume (cm^3) and simulated mass (kg); with --dmg "
        "also the node count of their DMG at the default parameters (takes seconds per "
        "object).",
    )
    p.add_argument(
        "names",
        nargs="*",
        metavar="NAME",
        help="only these objects (built-in names or own:NAME); default all",
    )
    p.add_argument("--builtin", action="store_true", help="only the built-in objects")
    p.add_argument("--dmg", action="store_true", help="also build each DMG and count its nodes")
    p.add_argument("--json", action="store_true", help="print one JSON list")
    p.set_defaults(func=run)


def all_names() -> tuple[str, ...]:
    """Every listed object: the built-ins, then the own set as ``own:NAME``."""
    return BUILTIN_OBJECTS + tuple(OWN_PREFIX + n for n in own_objects())


def object_rows(names: list[str], dmg: bool) -> list[dict[str, Any]]:
    """One plain-JSON row per object (lengths in mm, volume in mm^3, mass in kg).

    Raises:
        UnknownObjectError: A name is neither built-in nor ``own:NAME``.
    """
    known = all_names()
    unknown = [n for n in names if n not in known]
    if unknown:
        raise UnknownObjectError(
            f"unknown object {unknown[0]!r}; `dmg-gym objects` lists the built-ins "
            f"({', '.join(BUILTIN_OBJECTS)}) and own:NAME (e.g. {known[len(BUILTIN_OBJECTS)]})"
        )
    from dmg_gym.sim.object_body import ObjectPhysics
    from planners.dmg.params import DmgParams
    from planners.mesh.io import load_object
    from planners.mesh.objects import describe_builtin
    from planners.mesh.procedural import describe_own

    mass_kg = ObjectPhysics().mass  # the envs simulate every object at this mass
    rows = []
    for name in names:
        mesh, _ = load_object(name)
        own = name.startswith(OWN_PREFIX)
        row: dict[str, Any] = {
            "name": name,
            "kind": "own" if own else "built-in",
            "extents_mm": [round(float(x) * 1e3, 1) for x in mesh.extents],
            "volume_mm3": round(float(mesh.volume) * 1e9, 1),
            "mass_kg": mass_kg,
            "description": describe_own(name) if own else describe_builtin(name),
        }
        if dmg:
            from planners.dmg.build import build_dmg

            row["dmg_nodes"] = int(build_dmg(mesh, DmgParams(), name=name).n_nodes)
        rows.append(row)
    return rows


def table_lines(rows: list[dict[str, Any]]) -> list[str]:
    """A text table of :func:`object_rows` (volume in cm^3)."""
    dmg = bool(rows) and "dmg_nodes" in rows[0]
    head = f"{'name':<22} {'kind':<9} {'size x*y*z mm':<21} {'volume cm3':>10} {'mass kg':>7}"
    lines = [head + (f" {'DMG nodes':>9}" if dmg else "")]
    for r in rows:
        size = " x ".join(f"{x:.0f}" for x in r["extents_mm"])
        line = (
            f"{r['name']:<22} {r['kind']:<9} {size:<21} "
            f"{r['volume_mm3'] * 1e-3:>10.1f} {r['mass_kg']:>7.2f}"
        )
        lines.append(line + (f" {r['dmg_nodes']:>9d}" if dmg else ""))
    return lines


def run(args: argparse.Namespace) -> int:
    """Run ``dmg-gym objects``; returns the exit code."""
    names = list(args.names) or list(BUILTIN_OBJECTS if args.builtin else all_names())
    rows = object_rows(names, args.dmg)
    if args.json:
        sys.stdout.write(json.dumps(rows) + "\n")
    else:
        sys.stdout.write("\n".join(table_lines(rows)) + "\n")
    return 0
