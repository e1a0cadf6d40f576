"""Batched gripper boxes of DMG states, for vectorised gripper/gripper clearance tests."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from planners.planning.context import PlannerContext
from planners.planning.gripper_model import GripperBoxes, GripperGeometry, gripper_boxes_batch


def state_directions(
    ctx: PlannerContext, nodes: npt.ArrayLike, bins: npt.ArrayLike
) -> npt.NDArray[np.float64]:
    """(S, 3) finger directions of states, as :func:`planners.planning.grasp.finger_directions`.

    Args:
        ctx: Planner context.
        nodes: (S,) principal nodes.
        bins: (S,) angle bins in each node's component frame.
    """
    n_idx = np.asarray(nodes, dtype=np.int64).reshape(-1)
    phi = np.asarray(bins, dtype=np.int64).reshape(-1) * ctx.graph.params.angle_res_rad
    u, v = ctx.tangent_uv[0][n_idx], ctx.tangent_uv[1][n_idx]
    return np.asarray(np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v, dtype=np.float64)


def state_boxes(
    ctx: PlannerContext, pairs: npt.ArrayLike, bins: npt.ArrayLike, geom: GripperGeometry
) -> GripperBoxes:
    """Gripper boxes of DMG states ``(pair, bin)`` at their bin angle (as ``state_grasp``).

    Args:
        ctx: Planner context.
        pairs: (S,) secondary-table pairs.
        bins: (S,) angle bins.
        geom: Gripper volumes.
    """
    t = ctx.table
    p = np.asarray(pairs, dtype=np.int64).reshape(-1)
    nodes = t.principal[p]
    return gripper_boxes_batch(
        ctx.graph.node_contacts_in_object[nodes],
        t.hit_in_object[p],
        state_directions(ctx, nodes, bins),
        geom,
    )
