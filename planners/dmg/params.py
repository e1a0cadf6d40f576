"""Parameters of DMG generation (paper section V-A), validated, in SI units."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from planners.errors import InvalidParameterError

#: Objects larger than this (bounding-box diagonal, metres) are refused: a gripper with a
#: 50 mm opening cannot manipulate them, and a wrong ``--units`` is the usual cause.
MAX_OBJECT_SIZE_M = 2.0


@dataclass(frozen=True)
class DmgParams:
    """Parameters of DMG generation.

    Attributes:
        area_res_m: Surface area resolution ``r_area`` (seed spacing of the supervoxel-style
            segmentation), metres.
        angle_res_rad: Finger angle resolution ``r_angle``, radians. ``2*pi / angle_res_rad``
            must be a whole number of bins.
        finger_length_m: Finger length ``l_f`` that can collide with the object, metres.
        finger_radius_m: Half thickness of the finger volume (a capsule whose rounded end is
            the hemispherical fingertip), metres.
        normal_threshold: ``delta_n`` of eq. (1): neighbouring areas whose unit normals differ
            by more than this (Euclidean norm) are not connected by a translation.
        sample_spacing_m: Spacing of the dense deterministic surface sampling, metres. ``None``
            derives it from ``area_res_m``.
        collision_tolerance_m: Geometric tolerance of the finger collision test: the object
            must intrude deeper than this into the finger volume to count as a collision,
            metres.
    """

    area_res_m: float = 0.010
    angle_res_rad: float = math.radians(5.0)
    finger_length_m: float = 0.040
    finger_radius_m: float = 0.003
    normal_threshold: float = 0.15
    sample_spacing_m: float | None = None
    collision_tolerance_m: float = 0.0005

    def __post_init__(self) -> None:
        def positive(name: str, value: float, hint: str) -> None:
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InvalidParameterError(
                    f"{name} must be a positive finite number, got {value!r}; {hint}"
                )

        positive("area_res_m", self.area_res_m, "use e.g. 0.010 (10 mm)")
        if not 0.001 <= self.area_res_m <= 0.2:
            raise InvalidParameterError(
                f"area resolution {self.area_res_m * 1e3:g} mm is outside 1..200 mm; "
                "choose --area-res-mm between 1 and 200"
            )
        positive("angle_res_rad", self.angle_res_rad, "use e.g. 5 degrees")
        bins = 2.0 * math.pi / self.angle_res_rad
        if abs(bins - round(bins)) > 1e-6 or not 4 <= round(bins) <= 3600:
            raise InvalidParameterError(
                f"angle resolution {math.degrees(self.angle_res_rad):g} deg must divide 360 deg "
                "into 4..3600 equal bins; use e.g. 5, 10, 15 or 20 degrees"
            )
        positive("finger_length_m", self.finger_length_m, "use e.g. 0.040 (40 mm)")
        if self.finger_length_m > 0.5:
            raise InvalidParameterError(
                f"finger length {self.finger_length_m * 1e3:g} mm is over 500 mm; use e.g. 40 mm"
            )
        positive("finger_radius_m", self.finger_radius_m, "use e.g. 0.003 (3 mm)")
        positive("normal_threshold", self.normal_threshold, "use e.g. 0.15")
        if self.normal_threshold > 2.0:
            raise InvalidParameterError(
                f"normal threshold {self.normal_threshold} exceeds 2 (the largest possible "
                "difference of unit normals); use a value in (0, 2]"
            )
        if self.sample_spacing_m is not None:
            positive("sample_spacing_m", self.sample_spacing_m, "or leave it None")
        positive("collision_tolerance_m", self.collision_tolerance_m, "use e.g. 0.0005")

    @classmethod
    def from_edge_units(
        cls,
        area_res_mm: float = 10.0,
        angle_res_deg: float = 5.0,
        finger_length_mm: float = 40.0,
        normal_threshold: float = 0.15,
        **kwargs: Any,
    ) -> DmgParams:
        """Build parameters from the CLI's millimetres and degrees."""
        return cls(
            area_res_m=area_res_mm * 1e-3,
            angle_res_rad=math.radians(angle_res_deg),
            finger_length_m=finger_length_mm * 1e-3,
            normal_threshold=normal_threshold,
            **kwargs,
        )

    @property
    def n_angles(self) -> int:
        """Number ``K_angle`` of discrete finger angles in ``A_360``."""
        return round(2.0 * math.pi / self.angle_res_rad)

    @property
    def angle_res_deg(self) -> float:
        """``r_angle`` in degrees (for reports)."""
        return math.degrees(self.angle_res_rad)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (SI units), as stored in graph files."""
        return asdict(self)

    def to_report(self) -> dict[str, Any]:
        """Human-facing form in the CLI's units (mm, degrees)."""
        return {
            "area_res_mm": self.area_res_m * 1e3,
            "angle_res_deg": self.angle_res_deg,
            "finger_length_mm": self.finger_length_m * 1e3,
            "finger_radius_mm": self.finger_radius_m * 1e3,
            "normal_threshold": self.normal_threshold,
            "sample_spacing_mm": None
            if self.sample_spacing_m is None
            else self.sample_spacing_m * 1e3,
            "collision_tolerance_mm": self.collision_tolerance_m * 1e3,
        }
