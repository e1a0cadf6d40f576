"""Pictures of a DMG: the object as a translucent mesh, nodes coloured by component, edges."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt
import trimesh

from planners.atomic import atomic_path
from planners.dmg.graph import DexterousManipulationGraph
from planners.mesh.simplify import simplify_to_face_count

#: Meshes are drawn with at most this many triangles (matplotlib's 3D is slow).
MAX_DRAWN_FACES = 6_000
#: Default views, (elevation, azimuth) in degrees: from above on one side, and from below
#: on the opposite side, so that every face of a box is seen once from outside.
DEFAULT_VIEWS: tuple[tuple[float, float], ...] = ((28.0, -60.0), (-28.0, 120.0))
#: Components are listed in a legend up to this count.
MAX_LEGEND = 16


_PALETTES = ("tab10", "Dark2", "Set1")
_PALETTE_SIZE = 10 + 8 + 9


def component_colors(n_components: int) -> npt.NDArray[np.float64]:
    """(C, 4) RGBA colours from qualitative colormaps (tab10, Dark2, Set1), then repeating."""
    from matplotlib import colormaps

    palette = np.vstack([colormaps[name](np.arange(colormaps[name].N)) for name in _PALETTES])
    return palette[np.arange(n_components) % len(palette)]


def _mesh_for_drawing(
    mesh: trimesh.Trimesh,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(F, 3, 3) triangles and (S, 2, 3) sharp feature edges (over 30 deg), both in mm."""
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if len(faces) > MAX_DRAWN_FACES:
        vertices, faces, _ = simplify_to_face_count(vertices, faces, MAX_DRAWN_FACES)
    drawn = trimesh.Trimesh(vertices * 1e3, faces, process=False)
    sharp = drawn.face_adjacency_edges[drawn.face_adjacency_angles > np.radians(30.0)]
    return drawn.triangles, drawn.vertices[sharp]


def _shade(triangles_mm: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(F, 4) grey face colours lit from a fixed direction, translucent."""
    normals = np.cross(
        triangles_mm[:, 1] - triangles_mm[:, 0], triangles_mm[:, 2] - triangles_mm[:, 0]
    )
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    light = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    level = 0.55 + 0.35 * np.abs(normals @ light)
    colors = np.empty((len(triangles_mm), 4))
    colors[:, :3] = level[:, None] * np.array([0.80, 0.82, 0.86])
    colors[:, 3] = 0.22
    return colors


def plot_graph(
    graph: DexterousManipulationGraph | None,
    path: str | os.PathLike[str],
    mesh: trimesh.Trimesh | None = None,
    title: str | None = None,
    views: Sequence[tuple[float, float]] = DEFAULT_VIEWS,
    dpi: int = 110,
) -> Path:
    """Draw a DMG (and/or its object) to a PNG file, written atomically.

    Each view is a 3D plot in millimetres with equal axis scales: the mesh translucent grey,
    every node a dot at its contact point (lifted 1 mm along its normal so it is not hidden
    in the surface) coloured by its connected component, every edge a thin line of the
    same colour.

    Args:
        graph: The graph, or ``None`` to draw only the mesh.
        path: Output PNG path; its folder is created if missing.
        mesh: The object mesh in metres, or ``None`` to draw the nodes without it.
        title: Figure title; default: object name and counts.
        views: ``(elevation_deg, azimuth_deg)`` of each side-by-side view.
        dpi: Resolution of the PNG.

    Returns:
        The path written.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    points: list[npt.NDArray[np.float64]] = []
    triangles, sharp = (None, None) if mesh is None else _mesh_for_drawing(mesh)
    if triangles is not None:
        points.append(triangles.reshape(-1, 3))
    if graph is not None and graph.n_nodes:
        lifted = (graph.node_contacts_in_object + 1e-3 * graph.node_normals_in_object) * 1e3
        colors = component_colors(max(graph.n_components, 1))[graph.node_component]
        edges = graph.edges()
        points.append(lifted)
    if not points:
        raise ValueError("nothing to draw: pass a graph with nodes or a mesh")
    allpts = np.vstack(points)
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    pad = 0.03 * max(float((hi - lo).max()), 1.0)
    lo, hi = lo - pad, hi + pad  # equal scales: the box aspect follows the ranges

    fig = Figure(figsize=(6.2 * len(views), 6.4), dpi=dpi)
    FigureCanvasAgg(fig)
    for k, (elev, azim) in enumerate(views):
        ax = fig.add_subplot(1, len(views), k + 1, projection="3d")
        if triangles is not None:
            ax.add_collection3d(
                Poly3DCollection(triangles, facecolors=_shade(triangles), edgecolors="none")
            )
            if sharp is not None and len(sharp):
                ax.add_collection3d(
                    Line3DCollection(sharp, colors="0.45", linewidths=0.5, alpha=0.8)
                )
        if graph is not None and graph.n_nodes:
            if len(edges):
                ax.add_collection3d(
                    Line3DCollection(
                        lifted[edges], colors=colors[edges[:, 0]], linewidths=0.6, alpha=0.7
                    )
                )
            ax.scatter(*lifted.T, c=colors, s=9, depthshade=False, edgecolors="none")
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(tuple(hi - lo), zoom=0.95)
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_zlabel("z (mm)")
        ax.tick_params(labelsize=7)
        side = "above" if elev >= 0 else "below"
        ax.set_title(f"seen from {side} (elevation {elev:g}°, azimuth {azim:g}°)", fontsize=9)
    if title is None and graph is not None:
        p = graph.params
        title = (
            f"DMG of {graph.object_name}: {graph.n_nodes} nodes, {graph.n_edges} edges, "
            f"{graph.n_components} components  (r_area {p.area_res_m * 1e3:g} mm, "
            f"r_angle {p.angle_res_deg:g}°, δn {p.normal_threshold:g})"
        )
    if title:
        fig.suptitle(title, fontsize=11, y=0.995)
    if graph is not None and 0 < graph.n_components <= MAX_LEGEND:
        sizes = np.bincount(graph.node_component, minlength=graph.n_components)
        handles = [
            Line2D([], [], marker="o", ls="", color=c, label=f"component {i} ({sizes[i]} nodes)")
            for i, c in enumerate(component_colors(graph.n_components))
        ]
        fig.legend(handles=handles, loc="lower center", ncol=min(4, len(handles)), fontsize=8)
    elif graph is not None and graph.n_components:
        fig.text(
            0.5,
            0.02,
            f"{graph.n_components} components; node colours repeat every "
            f"{_PALETTE_SIZE} components",
            ha="center",
            fontsize=8,
        )
    legend_rows = (
        math.ceil(graph.n_components / 4) if graph and graph.n_components <= MAX_LEGEND else 0
    )
    bottom = 0.05 + 0.03 * legend_rows
    fig.subplots_adjust(left=0.0, right=1.0, top=0.90, bottom=bottom, wspace=0.0)
    return _save_atomic(fig, Path(path))


def _save_atomic(fig: object, path: Path) -> Path:
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", bbox_inches="tight", pad_inches=0.15)  # type: ignore[attr-defined]
    return path
