"""Wall and sim time and accuracy of the executed primitives in the side-grasp layout.

Translation 20 mm (box, pushed down from above; box toward the palm; cylinder), rotation
-30 deg (box, arc push about the fixed contact), handover (box, cylinder). Each run builds
its scene (``dmg_gym.sim.held_scene.held_object``) and executes the whole procedure
(approach, push or grasp, leave). Prints one JSON object with a list ``runs``.
Run: ``python bench/bench_primitives.py``.
"""

from __future__ import annotations

import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dmg_gym.robot.handover import grasp_state, hand_over
from dmg_gym.robot.primitive_execution import execute_rotation, execute_translation
from dmg_gym.sim.held_scene import held_object
from planners.mesh.objects import load_builtin

PALM_GRASP = ((0.02, 0.0, 0.003), (0.02, 0.04, 0.003), (0.0, 0.0, 1.0))
TAKE_MAT = np.column_stack([(1.0, 0, 0), (0, -1.0, 0), (0, 0, -1.0)])
TAKE_IN_OBJECT = {"box": (0.05, 0.02, 0.015), "cylinder": (0.0, 0.0, 0.05)}


def translation(name: str, t_mm: tuple[float, float, float], palm: bool) -> dict[str, object]:
    """One 20 mm translation; error = |achieved - commanded| contact shift, holder frame."""
    ctl = held_object(name, PALM_GRASP if palm else None)
    t = np.array(t_mm) / 1000.0
    t0 = time.perf_counter()
    res = execute_translation(ctl, "right", load_builtin(name), t)
    wall = time.perf_counter() - t0
    shift = np.array(res.contact_shift_in_tcp)
    return {
        "primitive": "translation",
        "object": name,
        "commanded_mm": list(t_mm),
        "achieved_mm": np.round(shift * 1000, 3).tolist(),
        "error_mm": round(float(np.linalg.norm(shift - t)) * 1000, 3),
        "success": res.success,
        "wall_s": round(wall, 3),
        "sim_s": round(res.duration, 3),
    }


def rotation(name: str, angle_deg: float) -> dict[str, object]:
    """One arc push; drift = motion of the fixed contact on the object after leaving."""
    ctl = held_object(name)
    t0 = time.perf_counter()
    res = execute_rotation(ctl, "right", load_builtin(name), np.radians(angle_deg), 0.015)
    wall = time.perf_counter() - t0
    return {
        "primitive": "rotation",
        "object": name,
        "commanded_deg": angle_deg,
        "achieved_deg": round(float(np.degrees(res.rotation)), 3),
        "contact_drift_mm": round(float(np.linalg.norm(res.contact_shift_in_tcp)) * 1000, 3),
        "success": res.success,
        "wall_s": round(wall, 3),
        "sim_s": round(res.duration, 3),
    }


def handover(name: str) -> dict[str, object]:
    """Right-to-left handover; object motion during it and 1 s after, tip forces."""
    ctl = held_object(name)
    pos0, mat0 = ctl.object_pose()
    t0 = time.perf_counter()
    res = hand_over(ctl, "right", pos0 + mat0 @ np.array(TAKE_IN_OBJECT[name]), TAKE_MAT)
    wall = time.perf_counter() - t0
    moved = float(np.linalg.norm(ctl.object_pose()[0] - pos0))
    p0 = ctl.object_in_gripper("left")[0]
    ctl.wait(1.0)
    slip = float(np.linalg.norm(ctl.object_in_gripper("left")[0] - p0))
    state = grasp_state(ctl, "left")
    return {
        "primitive": "handover",
        "object": name,
        "success": res.success and state.held,
        "object_moved_mm": round(moved * 1000, 3),
        "slip_in_1s_mm": round(slip * 1000, 4),
        "left_tip_forces_n": [round(f, 2) for f in state.tip_forces],
        "wall_s": round(wall, 3),
        "sim_s": round(res.duration, 3),
    }


def main() -> None:
    """Run every primitive once and print the JSON report."""
    runs = [
        translation("box", (0.0, -20.0, 0.0), palm=False),
        translation("box", (0.0, 0.0, 20.0), palm=True),
        translation("cylinder", (0.0, -20.0, 0.0), palm=False),
        rotation("box", -30.0),
        rotation("cylinder", -30.0),
        handover("box"),
        handover("cylinder"),
    ]
    print(json.dumps({"machine": platform.machine(), "runs": runs}, indent=2))


if __name__ == "__main__":
    main()
