"""Where the YuMi MJCF lives, how to load it, and the names of its joints, actuators and sites."""

from __future__ import annotations

import importlib.resources
from dataclasses import dataclass
from pathlib import Path

import mujoco

from dmg_gym.robot.kinematics import SIDES, Side
from planners.errors import DmgError, InvalidParameterError


class ModelAssetError(DmgError, FileNotFoundError):
    """The YuMi MJCF files cannot be found (a broken install or checkout)."""


#: ABB joint names of one arm in chain order (the redundant axis "joint_7" is third).
ARM_JOINTS: tuple[str, ...] = (
    "joint_1",
    "joint_2",
    "joint_7",
    "joint_3",
    "joint_4",
    "joint_5",
    "joint_6",
)
#: Link bodies of one arm in chain order (``link_7`` is the flange).
ARM_LINKS: tuple[str, ...] = tuple(f"link_{i}" for i in range(1, 8))
#: Finger slide joints / bodies of one gripper; each joint value is half the opening, metres.
FINGERS: tuple[str, str] = ("finger_r", "finger_l")
#: Fingertip (hemisphere) geoms of one gripper, in the order of :data:`FINGERS`.
FINGERTIPS: tuple[str, str] = ("fingertip_r", "fingertip_l")

#: Unprefixed names of things that belong to the scene, not to an arm.
BASE_BODY = "yumi_base"
TABLE_GEOM = "table"
FLOOR_GEOM = "floor"
CAMERAS: tuple[str, str] = ("overview", "grasp")
HOME_KEYFRAME = "home"

SCENE_FILE = "scene.xml"
ROBOT_FILE = "yumi.xml"


@dataclass(frozen=True)
class ArmNames:
    """Every MJCF name of one arm (side prefix included).

    Attributes:
        side: ``"left"`` or ``"right"``.
        joints: Arm joint names in chain order, 7 entries; the arm actuators share them.
        actuators: Position-servo actuator names (ctrl = joint angle, rad), 7 entries.
        gripper_actuator: Gripper servo (ctrl = opening, m, 0 .. 0.05; force limit in
            ``model.actuator_forcerange``, at most 20 N).
        opening_tendon: Fixed tendon whose length is the gripper opening, metres.
        finger_joints: Finger slide joints (``finger_r``, ``finger_l``).
        finger_bodies: Finger bodies, same order.
        fingertip_geoms: Hemispherical fingertip geoms, same order.
        links: Link bodies in chain order; ``links[-1]`` is the flange.
        gripper_body: Gripper base body.
        tcp_site: Site at the fingertip centre between the fingers.
        wrist_camera: Camera on the gripper base aimed at the grasp (``{side}/wrist_cam``).
    """

    side: Side
    joints: tuple[str, ...]
    actuators: tuple[str, ...]
    gripper_actuator: str
    opening_tendon: str
    finger_joints: tuple[str, str]
    finger_bodies: tuple[str, str]
    fingertip_geoms: tuple[str, str]
    links: tuple[str, ...]
    gripper_body: str
    tcp_site: str
    wrist_camera: str

    def __post_init__(self) -> None:
        if self.side not in SIDES:
            raise InvalidParameterError(f"side must be 'left' or 'right', got {self.side!r}")


def arm_names(side: Side) -> ArmNames:
    """The MJCF names of one arm.

    Args:
        side: ``"left"`` or ``"right"``.

    Returns:
        The :class:`ArmNames` of that arm.
    """
    if side not in SIDES:
        raise InvalidParameterError(f"side must be 'left' or 'right', got {side!r}")
    p = f"{side}/"
    joints = tuple(p + j for j in ARM_JOINTS)
    return ArmNames(
        side=side,
        joints=joints,
        actuators=joints,
        gripper_actuator=p + "gripper",
        opening_tendon=p + "opening",
        finger_joints=(p + FINGERS[0], p + FINGERS[1]),
        finger_bodies=(p + FINGERS[0], p + FINGERS[1]),
        fingertip_geoms=(p + FINGERTIPS[0], p + FINGERTIPS[1]),
        links=tuple(p + link for link in ARM_LINKS),
        gripper_body=p + "gripper_base",
        tcp_site=p + "tcp",
        wrist_camera=p + "wrist_cam",
    )


def _assets_dir() -> Path:
    """The folder holding ``yumi/`` (installed package data or the source checkout)."""
    try:
        root = importlib.resources.files("dmg_gym.assets")
        candidate = root / "yumi" / SCENE_FILE
        if isinstance(candidate, Path) and candidate.is_file():
            return candidate.parents[1]
    except ModuleNotFoundError:
        pass
    return Path(__file__).resolve().parents[2] / "assets"


def yumi_asset_dir() -> Path:
    """The ``assets/yumi`` folder.

    Raises:
        ModelAssetError: If the folder or its ``scene.xml`` is missing.
    """
    folder = _assets_dir() / "yumi"
    if not (folder / SCENE_FILE).is_file():
        raise ModelAssetError(
            f"YuMi model not found at {folder}: reinstall dmg-gym (pip install .) or restore "
            "assets/yumi/ in the source checkout"
        )
    return folder


def yumi_scene_path() -> Path:
    """Path of ``assets/yumi/scene.xml`` (robot, table, floor, lights, cameras, keyframe)."""
    return yumi_asset_dir() / SCENE_FILE


def yumi_robot_path() -> Path:
    """Path of ``assets/yumi/yumi.xml`` (the robot alone)."""
    return yumi_asset_dir() / ROBOT_FILE


def load_yumi_model(scene: bool = True) -> mujoco.MjModel:
    """Compile the YuMi model.

    Args:
        scene: If true, the full scene (table, cameras, ``home`` keyframe); else the robot
            alone.

    Returns:
        The compiled ``mujoco.MjModel``.
    """
    path = yumi_scene_path() if scene else yumi_robot_path()
    return mujoco.MjModel.from_xml_path(str(path))
