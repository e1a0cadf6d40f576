"""Domain randomization of the envs: friction, object mass, simulated-camera pose noise."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]


def _range(name: str, value: tuple[float, float] | None, lo: float) -> None:
    if value is None:
        return
    a, b = (float(v) for v in value)
    if not (np.isfinite(a) and np.isfinite(b) and lo < a <= b):
        raise InvalidParameterError(
            f"{name} must be (low, high) with {lo} < low <= high, got {value}"
        )


@dataclass(frozen=True)
class DomainRandomization:
    """What is resampled from the env's ``np_random`` at every reset (all off by default).

    Attributes:
        friction_scale_range: ``(low, high)`` factor on the sliding and torsional friction
            of the object and fingertip geoms, or ``None``.
        mass_range_kg: ``(low, high)`` object mass (inertia scaled with it), or ``None``.
        camera_pos_noise_m: Std of the Gaussian noise on the observed object position, m.
        camera_rot_noise_rad: Std of the rotation-vector noise on the observed object
            orientation, rad (the paper's camera + AprilTag pose estimate).
    """

    friction_scale_range: tuple[float, float] | None = None
    mass_range_kg: tuple[float, float] | None = None
    camera_pos_noise_m: float = 0.0
    camera_rot_noise_rad: float = 0.0

    def __post_init__(self) -> None:
        _range("friction_scale_range", self.friction_scale_range, 0.0)
        _range("mass_range_kg", self.mass_range_kg, 0.0)
        for name in ("camera_pos_noise_m", "camera_rot_noise_rad"):
            v = float(getattr(self, name))
            if not (np.isfinite(v) and v >= 0.0):
                raise InvalidParameterError(f"{name} must be a finite std >= 0, got {v}")

    @property
    def camera_noise(self) -> bool:
        """Whether observed object poses are noisy."""
        return self.camera_pos_noise_m > 0.0 or self.camera_rot_noise_rad > 0.0


class ModelRandomizer:
    """Restores the pristine model values and writes freshly sampled ones at each reset.

    Args:
        model: The env's model (mutated in place).
        object_body: Body id of the object.
        friction_geoms: Geom ids whose friction is scaled.
        extra_restore: Actuator ids whose ``actuator_forcerange`` is restored at reset (the
            grip force is set through it).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        object_body: int,
        friction_geoms: npt.NDArray[np.int64],
        extra_restore: npt.NDArray[np.int64],
    ) -> None:
        self.model = model
        self.body = object_body
        self.geoms = friction_geoms
        self.actuators = extra_restore
        self.friction0 = model.geom_friction[friction_geoms].copy()
        self.mass0 = float(model.body_mass[object_body])
        self.inertia0 = model.body_inertia[object_body].copy()
        self.forcerange0 = model.actuator_forcerange[extra_restore].copy()
        self._scratch = mujoco.MjData(model)
        self._mass_changed = False

    def reset(self, dr: DomainRandomization, rng: np.random.Generator) -> dict[str, float]:
        """Restore, then sample and apply ``dr``; returns the sampled values."""
        m = self.model
        m.geom_friction[self.geoms] = self.friction0
        m.body_mass[self.body] = self.mass0
        m.body_inertia[self.body] = self.inertia0
        m.actuator_forcerange[self.actuators] = self.forcerange0
        out = {"friction_scale": 1.0, "object_mass_kg": self.mass0}
        if dr.friction_scale_range is not None:
            s = float(rng.uniform(*dr.friction_scale_range))
            m.geom_friction[self.geoms, :2] = self.friction0[:, :2] * s
            out["friction_scale"] = s
        if dr.mass_range_kg is not None:
            mass = float(rng.uniform(*dr.mass_range_kg))
            m.body_mass[self.body] = mass
            m.body_inertia[self.body] = self.inertia0 * (mass / self.mass0)
            out["object_mass_kg"] = mass
        if dr.mass_range_kg is not None or self._mass_changed:
            # the derived constants (subtree masses, dof_invweight0 that scales the
            # constraint impedance) must follow the mass, else a heavier object than the
            # compiled one drives the contacts unstable
            mujoco.mj_setConst(m, self._scratch)
        self._mass_changed = dr.mass_range_kg is not None
        return out


def noisy_pose(
    pos: FloatArray, mat: FloatArray, dr: DomainRandomization, rng: np.random.Generator
) -> tuple[FloatArray, FloatArray]:
    """A camera-like estimate of a pose: Gaussian position and rotation-vector noise.

    Args:
        pos: (3,) true position, m.
        mat: (3, 3) true rotation.
        dr: Noise levels.
        rng: The env's ``np_random``.

    Returns:
        ``(pos (3,), mat (3, 3))`` perturbed (copies).
    """
    p = pos + rng.normal(0.0, dr.camera_pos_noise_m, 3) if dr.camera_pos_noise_m else pos.copy()
    if not dr.camera_rot_noise_rad:
        return p, mat.copy()
    rv = rng.normal(0.0, dr.camera_rot_noise_rad, 3)
    quat = np.empty(4)
    mujoco.mju_axisAngle2Quat(
        quat, rv / max(float(np.linalg.norm(rv)), 1e-12), float(np.linalg.norm(rv))
    )
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, quat)
    return p, rot.reshape(3, 3) @ mat
