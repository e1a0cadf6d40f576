"""Raw mj_step rate of the YuMi scene with a free 60 x 40 x 30 mm, 100 g box on the table.

Prints one JSON object: steps, seconds, steps_per_s, real_time_factor, contacts, model sizes.
Run: ``MUJOCO_GL=egl python bench/bench_mujoco_step.py [--steps N]``.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dmg_gym.robot.model import HOME_KEYFRAME, yumi_scene_path


def build_model() -> tuple[mujoco.MjModel, np.ndarray]:
    """Scene plus a free box resting on the table between the grippers; returns qpos0 too."""
    spec = mujoco.MjSpec.from_file(str(yumi_scene_path()))
    body = spec.worldbody.add_body(name="object", pos=[0.40, 0.0, 0.015])
    body.add_freejoint(name="object")
    body.add_geom(name="object", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.03, 0.02, 0.015], mass=0.1)
    spec.delete(spec.key(HOME_KEYFRAME))
    model = spec.compile()
    home = load_home()
    qpos = model.qpos0.copy()
    qpos[: home.size] = home
    return model, qpos


def load_home() -> np.ndarray:
    """The ``home`` keyframe qpos of the plain scene."""
    model = mujoco.MjModel.from_xml_path(str(yumi_scene_path()))
    return model.key(HOME_KEYFRAME).qpos.copy()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    model, qpos = build_model()
    data = mujoco.MjData(model)
    home_ctrl = mujoco.MjModel.from_xml_path(str(yumi_scene_path())).key(HOME_KEYFRAME).ctrl
    rates = []
    contacts = 0
    for _ in range(args.repeats):
        mujoco.mj_resetData(model, data)
        data.qpos[:] = qpos
        data.ctrl[:] = home_ctrl
        mujoco.mj_forward(model, data)
        t0 = time.perf_counter()
        for _ in range(args.steps):
            mujoco.mj_step(model, data)
        rates.append(args.steps / (time.perf_counter() - t0))
        contacts = int(data.ncon)
    best = max(rates)
    print(
        json.dumps(
            {
                "bench": "mujoco_step_yumi_scene",
                "steps": args.steps,
                "repeats": args.repeats,
                "steps_per_s": round(best, 1),
                "steps_per_s_median": round(float(np.median(rates)), 1),
                "real_time_factor": round(best * model.opt.timestep, 2),
                "timestep": model.opt.timestep,
                "nq": model.nq,
                "nv": model.nv,
                "ngeom": model.ngeom,
                "contacts_at_end": contacts,
                "mujoco": mujoco.__version__,
                "python": platform.python_version(),
            }
        )
    )


if __name__ == "__main__":
    main()
