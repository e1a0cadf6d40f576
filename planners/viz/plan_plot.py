"""Picture of a plan: object, DMG nodes, the principal finger's path and the grasps."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from planners.atomic import atomic_path
from planners.planning.context import PlannerContext
from planners.planning.plan_types import GraspConfig, InHandSequence, Plan

#: Colours of the paper's figures.
START, GOAL, SECOND, REGRASP, PATH = "red", "limegreen", "royalblue", "darkgreen", "darkorange"


def _finger(ax: Any, g: GraspConfig, color: str, length_m: float, label: str | None) -> None:
    """Both fingers of a grasp as segments from the contacts along the finger direction."""
    d = np.asarray(g.finger_direction) * length_m
    for i, contact in enumerate((g.contact_m, g.secondary_contact_m)):
        c = np.asarray(contact) * 1e3
        e = c + d * 1e3
        ax.plot(
            *zip(c, e, strict=True),
            color=color,
            lw=3.5,
            solid_capstyle="round",
            label=label if i == 0 else None,
        )
        ax.scatter(*c, color=color, s=22, depthshade=False)


def _path(ax: Any, seq: InHandSequence, color: str) -> None:
    """The principal fingertip's path as a polyline with arrows."""
    pts = np.asarray([w.contact_m for w in seq.path]) * 1e3
    if pts.shape[0] < 2:
        return
    ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=color, lw=2.0)
    seg = np.diff(pts, axis=0)
    keep = np.linalg.norm(seg, axis=1) > 1e-9
    ax.quiver(
        *pts[:-1][keep].T,
        *seg[keep].T,
        color=color,
        arrow_length_ratio=0.35,
        linewidth=1.2,
        normalize=False,
    )


def plot_plan(
    ctx: PlannerContext, plan: Plan, path: str | os.PathLike[str], title: str | None = None
) -> Path:
    """Draw ``plan`` on its object into a PNG (written atomically); returns the path.

    The object is translucent grey, the DMG nodes faint dots, the principal fingertip's
    path orange with arrows, the start grasp red and the goal green (fingers drawn along the
    finger direction); a regrasp also shows the second gripper (blue) and the first
    gripper's regrasp (dark green).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    mesh, g = ctx.mesh, ctx.graph
    fig = plt.figure(figsize=(8, 7), dpi=110)
    ax = fig.add_subplot(projection="3d")
    tris = np.asarray(mesh.vertices)[np.asarray(mesh.faces)] * 1e3
    ax.add_collection3d(
        Poly3DCollection(tris, facecolor=(0.6, 0.6, 0.65, 0.18), edgecolor=(0.3, 0.3, 0.3, 0.08))
    )
    nodes = g.node_contacts_in_object * 1e3
    ax.scatter(*nodes.T, s=4, color="grey", alpha=0.35, depthshade=False)
    flen = g.params.finger_length_m * 0.5
    if plan.kind == "in-hand":
        _path(ax, plan.in_hand, PATH)
        _finger(ax, plan.path[0], START, flen, "start")
        _finger(ax, plan.path[-1], GOAL, flen, "goal")
    elif plan.kind == "regrasp":
        for name in ("S0", "S1"):
            _path(ax, plan.sequences[name], PATH)
        _path(ax, plan.sequences["S2"], SECOND)
        s0, s1 = plan.sequences["S0"], plan.sequences["S1"]
        start = s0.path[0] if s0.path else plan.grasps["release_first"]
        goal = s1.path[-1] if s1.path else plan.grasps["grasp_first"]
        _finger(ax, start, START, flen, "start")
        _finger(ax, plan.grasps["grasp_second"], SECOND, flen, "second gripper")
        _finger(ax, plan.grasps["grasp_first"], REGRASP, flen, "first gripper regrasp")
        _finger(ax, goal, GOAL, flen, "goal")
    lo, hi = mesh.bounds * 1e3
    c, r = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) + 10.0
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.view_init(elev=28, azim=-60)
    head = title or f"{g.object_name}: {plan.kind}"
    if plan.kind == "infeasible":
        head += f"\n{plan.reason[:90]}"
    ax.set_title(head, fontsize=10)
    if plan.kind != "infeasible":
        ax.legend(loc="upper left", fontsize=8)
    out = Path(path)
    try:
        with atomic_path(out, suffix=".png") as tmp:
            fig.savefig(tmp, format="png", bbox_inches="tight")
    finally:
        plt.close(fig)
    return out
