"""In-hand primitive sequences (rotations, translations) and their simplification (V-D, V-E)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.dmg.angles import wrap_to_pi
from planners.errors import PlanningError

#: Two translations are collinear when the cosine of their angle exceeds 1 - this.
COLLINEAR_TOL = 1e-6
#: Rotations below this (radians) and translations below this (metres) are dropped.
ZERO_ROTATION_RAD = 1e-12
ZERO_TRANSLATION_M = 1e-12


@dataclass(frozen=True)
class Rotation:
    """Rotation of the fingers about the principal contact normal.

    Attributes:
        angle_rad: Signed rotation in the principal component's yz plane, radians.
    """

    angle_rad: float

    def to_dict(self) -> dict[str, Any]:
        """JSON form: degrees for people, radians for an exact round trip."""
        return {
            "type": "rotation",
            "angle_deg": math.degrees(self.angle_rad),
            "angle_rad": self.angle_rad,
        }


@dataclass(frozen=True)
class Translation:
    """Slide of the principal fingertip on the object.

    Attributes:
        vector_in_object: (3,) float64, fingertip displacement in the object frame, metres.
    """

    vector_in_object: npt.NDArray[np.float64]

    def __post_init__(self) -> None:
        v = np.asarray(self.vector_in_object, dtype=np.float64).reshape(-1)
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise PlanningError(f"a translation needs 3 finite numbers (metres), got {v!r}")
        v.setflags(write=False)
        object.__setattr__(self, "vector_in_object", v)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Translation) and bool(
            np.array_equal(self.vector_in_object, other.vector_in_object)
        )

    def __hash__(self) -> int:
        return hash(self.vector_in_object.tobytes())

    def to_dict(self) -> dict[str, Any]:
        """JSON form (metres)."""
        return {"type": "translation", "vector_m": [float(x) for x in self.vector_in_object]}


Primitive = Rotation | Translation


def primitive_from_dict(d: dict[str, Any]) -> Primitive:
    """Inverse of ``to_dict`` of :class:`Rotation` / :class:`Translation`."""
    if d.get("type") == "rotation":
        if "angle_rad" in d:
            return Rotation(float(d["angle_rad"]))
        return Rotation(math.radians(float(d["angle_deg"])))
    if d.get("type") == "translation":
        return Translation(np.asarray(d["vector_m"], dtype=np.float64))
    raise PlanningError(f"unknown primitive {d!r}: expected type 'rotation' or 'translation'")


def build_primitives(
    contacts_in_object: npt.ArrayLike,
    rotation_bins: npt.ArrayLike,
    start_angle_rad: float,
    goal_angle_rad: float,
    angle_res_rad: float,
    start_bin: int | None = None,
    goal_bin: int | None = None,
) -> list[Primitive]:
    """The unsimplified sequence ``gamma_0, t_0, ..., t_{M-1}, gamma_M``.

    Args:
        contacts_in_object: (M + 1, 3) principal contacts of the stations, metres; the first
            is the true start contact and the last the true goal contact (not area
            centroids), so the translations sum exactly to goal - start.
        rotation_bins: (M + 1,) signed rotation at each station, in bins.
        start_angle_rad: Exact start angle (may lie between bins).
        goal_angle_rad: Exact goal angle.
        angle_res_rad: Bin size ``r_angle``.
        start_bin: Bin the rotations start from (default: nearest bin of the start angle).
        goal_bin: Bin the rotations end at (default: nearest bin of the goal angle).

    Returns:
        Alternating rotations and translations; the rotations sum to
        ``goal - start`` (mod 2 pi): the first absorbs the start's offset from its bin, the
        last the goal's.
    """
    p = np.asarray(contacts_in_object, dtype=np.float64).reshape(-1, 3)
    rb = np.asarray(rotation_bins, dtype=np.int64).reshape(-1)
    if rb.shape[0] != p.shape[0]:
        raise PlanningError("need one rotation per station (M + 1 of them)")
    gam = rb * angle_res_rad
    sb = round(start_angle_rad / angle_res_rad) if start_bin is None else start_bin
    gb = round(goal_angle_rad / angle_res_rad) if goal_bin is None else goal_bin
    start_off = float(wrap_to_pi(sb * angle_res_rad - start_angle_rad))
    goal_off = float(wrap_to_pi(goal_angle_rad - gb * angle_res_rad))
    gam = gam.astype(np.float64)
    gam[0] += start_off
    gam[-1] += goal_off
    out: list[Primitive] = []
    m = p.shape[0] - 1
    for i in range(m):
        out.append(Rotation(float(gam[i])))
        out.append(Translation(p[i + 1] - p[i]))
    if m == 0:
        out.append(Rotation(float(gam[0])))
    else:
        out.append(Rotation(float(gam[m])))
    return out


def simplify(
    primitives: Sequence[Primitive], collinear_tol: float = COLLINEAR_TOL
) -> list[Primitive]:
    """Drop zero rotations/translations and merge consecutive collinear translations.

    Two translations merge only when no non-zero rotation lies between them and the cosine
    of their angle exceeds ``1 - collinear_tol``; merged vectors are summed, so the total
    displacement is unchanged. Consecutive rotations are summed likewise.
    """
    out: list[Primitive] = []
    for prim in primitives:
        if isinstance(prim, Rotation):
            if abs(prim.angle_rad) <= ZERO_ROTATION_RAD:
                continue
            if out and isinstance(out[-1], Rotation):
                merged = out[-1].angle_rad + prim.angle_rad
                out.pop()
                if abs(merged) > ZERO_ROTATION_RAD:
                    out.append(Rotation(merged))
                continue
            out.append(prim)
            continue
        v = prim.vector_in_object
        if float(np.linalg.norm(v)) <= ZERO_TRANSLATION_M:
            continue
        if out and isinstance(out[-1], Translation):
            u = out[-1].vector_in_object
            cos = float(u @ v) / (float(np.linalg.norm(u)) * float(np.linalg.norm(v)))
            if cos > 1.0 - collinear_tol:
                out[-1] = Translation(u + v)
                continue
        out.append(prim)
    return out


def total_translation(primitives: Sequence[Primitive]) -> npt.NDArray[np.float64]:
    """Sum of the translation vectors, metres."""
    total = np.zeros(3)
    for prim in primitives:
        if isinstance(prim, Translation):
            total = total + prim.vector_in_object
    return total


def total_rotation(primitives: Sequence[Primitive]) -> float:
    """Sum of the rotation angles, radians."""
    return float(sum(p.angle_rad for p in primitives if isinstance(p, Rotation)))
