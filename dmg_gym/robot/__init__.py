"""The ABB YuMi: MJCF model location and names, and an independent arm kinematics."""

from __future__ import annotations

from dmg_gym.robot.kinematics import SIDES, ArmPoses, Side, arm_fk, arm_joints
from dmg_gym.robot.model import (
    ARM_JOINTS,
    CAMERAS,
    HOME_KEYFRAME,
    ArmNames,
    ModelAssetError,
    arm_names,
    load_yumi_model,
    yumi_robot_path,
    yumi_scene_path,
)

__all__ = [
    "ARM_JOINTS",
    "CAMERAS",
    "HOME_KEYFRAME",
    "SIDES",
    "ArmNames",
    "ArmPoses",
    "ModelAssetError",
    "Side",
    "arm_fk",
    "arm_joints",
    "arm_names",
    "load_yumi_model",
    "yumi_robot_path",
    "yumi_scene_path",
]
