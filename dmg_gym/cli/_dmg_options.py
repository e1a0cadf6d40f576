"""Shared CLI options and helpers of the DMG subcommands (build, show, demo)."""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from typing import Any

import numpy as np
import trimesh

from planners.dmg.graph import DexterousManipulationGraph
from planners.dmg.params import DmgParams
from planners.errors import InvalidParameterError
from planners.mesh.io import UNITS_M, load_object

_EXAMPLES = {
    "area_res_mm": "10",
    "angle_res_deg": "5",
    "finger_length_mm": "40",
    "finger_radius_mm": "3",
    "normal_threshold": "0.15",
    "sample_spacing_mm": "2",
}


def add_object_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--units``."""
    parser.add_argument(
        "--units",
        choices=sorted(UNITS_M),
        default="m",
        help="length unit of a mesh file's coordinates (default m; built-ins ignore it)",
    )


def add_dmg_options(parser: argparse.ArgumentParser) -> None:
    """Add the DMG generation parameters, in millimetres and degrees."""
    defaults = DmgParams()
    group = parser.add_argument_group("DMG parameters")
    group.add_argument(
        "--area-res-mm",
        type=float,
        default=defaults.area_res_m * 1e3,
        help="surface area resolution r_area, mm (default %(default)g)",
    )
    group.add_argument(
        "--angle-res-deg",
        type=float,
        default=defaults.angle_res_deg,
        help="finger angle resolution r_angle, degrees; must divide 360 (default %(default)g)",
    )
    group.add_argument(
        "--finger-length-mm",
        type=float,
        default=defaults.finger_length_m * 1e3,
        help="finger length l_f, mm (default %(default)g)",
    )
    group.add_argument(
        "--finger-radius-mm",
        type=float,
        default=defaults.finger_radius_m * 1e3,
        help="finger half thickness, mm (default %(default)g)",
    )
    group.add_argument(
        "--normal-threshold",
        type=float,
        default=defaults.normal_threshold,
        help="delta_n of eq. (1): largest normal difference of a translation (default %(default)g)",
    )
    group.add_argument(
        "--sample-spacing-mm",
        type=float,
        default=None,
        help="surface sample spacing, mm (default: derived from --area-res-mm)",
    )


def params_from_args(args: argparse.Namespace) -> DmgParams:
    """Validated :class:`DmgParams` from the parsed options (raises InvalidParameterError)."""
    spacing = args.sample_spacing_mm
    for option in (
        "area_res_mm",
        "angle_res_deg",
        "finger_length_mm",
        "finger_radius_mm",
        "normal_threshold",
        "sample_spacing_mm",
    ):
        value = getattr(args, option)
        if value is not None and not (math.isfinite(value) and value > 0):
            flag = "--" + option.replace("_", "-")
            raise InvalidParameterError(
                f"{flag} must be a positive number, got {value:g}; e.g. {flag} {_EXAMPLES[option]}"
            )
    return DmgParams.from_edge_units(
        area_res_mm=args.area_res_mm,
        angle_res_deg=args.angle_res_deg,
        finger_length_mm=args.finger_length_mm,
        normal_threshold=args.normal_threshold,
        finger_radius_m=args.finger_radius_mm * 1e-3,
        sample_spacing_m=None if spacing is None else spacing * 1e-3,
    )


def load_object_reporting(spec: str, units: str) -> tuple[trimesh.Trimesh, str, list[str]]:
    """:func:`planners.mesh.io.load_object`, printing its repair warnings as ``warning:`` lines.

    Returns:
        ``(mesh, name, warnings)``: the mesh in metres, the object name and the messages.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mesh, name = load_object(spec, units=units)
    messages = [str(w.message) for w in caught]
    for message in messages:
        sys.stderr.write(f"warning: {message}\n")
    return mesh, name, messages


def build_graph(mesh: trimesh.Trimesh, params: DmgParams, name: str) -> DexterousManipulationGraph:
    """Build the DMG (imported lazily so that ``--help`` stays fast)."""
    from planners.dmg.build import build_dmg

    return build_dmg(mesh, params, name=name)


def mean_area_diameter_mm(graph: DexterousManipulationGraph) -> float | None:
    """Mean diameter of the graph's surface areas, mm (``None`` without areas)."""
    diameters = np.asarray(graph.area_diameters_m, dtype=np.float64)
    diameters = diameters[np.isfinite(diameters)]
    return float(diameters.mean() * 1e3) if diameters.size else None


def graph_report(graph: DexterousManipulationGraph, include_nodes: bool = False) -> dict[str, Any]:
    """Plain-JSON report of a graph: counts, timings, parameters and optionally every node."""
    report: dict[str, Any] = {
        "object": graph.object_name,
        "nodes": graph.n_nodes,
        "edges": graph.n_edges,
        "components": graph.n_components,
        "areas": graph.n_areas,
        "mean_area_diameter_mm": mean_area_diameter_mm(graph),
        "timings_s": {k: float(v) for k, v in graph.timings_s.items()},
        "params": graph.params.to_report(),
    }
    if include_nodes:
        contacts = graph.node_contacts_in_object
        normals = graph.node_normals_in_object
        report["node_list"] = [
            {
                "id": i,
                "contact_m": [float(x) for x in contacts[i]],
                "normal": [float(x) for x in normals[i]],
                "component": int(graph.node_component[i]),
                "angles_deg": [
                    [math.degrees(lo), math.degrees(hi)] for lo, hi in graph.angle_intervals_rad(i)
                ],
            }
            for i in range(graph.n_nodes)
        ]
    return report


def summary_lines(graph: DexterousManipulationGraph) -> list[str]:
    """A short human summary of a graph."""
    p = graph.params
    diameter = mean_area_diameter_mm(graph)
    t = graph.timings_s
    lines = [
        f"{graph.object_name}: {graph.n_nodes} nodes, {graph.n_edges} edges, "
        f"{graph.n_components} components, {graph.n_areas} areas"
        + ("" if diameter is None else f" (mean area diameter {diameter:.1f} mm)"),
        f"  r_area {p.area_res_m * 1e3:g} mm, r_angle {p.angle_res_deg:g} deg, "
        f"finger {p.finger_length_m * 1e3:g} mm, delta_n {p.normal_threshold:g}",
    ]
    if "total" in t:
        stages = ", ".join(
            f"{k} {t[k]:.2f} s" for k in ("sampling", "segmentation", "refinement") if k in t
        )
        lines.append(f"  built in {t['total']:.2f} s ({stages})")
    if t.get("kernel_load", 0.0) > 2.0:  # an empty numba cache: the kernels were compiled
        lines.append(
            f"  (first use: compiled the DMG kernels in {t['kernel_load']:.0f} s, "
            "cached on disk for every later run)"
        )
    return lines
