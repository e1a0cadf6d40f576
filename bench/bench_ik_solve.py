"""IK solves of the YuMi arms with the stall test and without, side by side.

    python bench/bench_ik_solve.py [--targets 200] [--seed 0]

Per arm, ``--targets`` seeded reachable targets (the FK of joint configurations within
0.6 rad of home, as the drag and handover planners ask) and as many out of reach (points
0.8 to 1.5 m in front of the robot, the pusher's stand-offs the planners try and drop).
Each is solved by ``ArmIK.solve`` with its stall test (the default) and with
``stall_iters=None`` (every failing solve runs to ``max_iter``, 200 as the planners
ask). Prints one JSON report: solves/s, mean iterations, and whether both give the same
answer (convergence flag and joint angles).
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import mujoco
import numpy as np

from dmg_gym.robot.ik import ArmIK
from dmg_gym.robot.kinematics import arm_fk, arm_joints
from dmg_gym.robot.model import arm_names, load_yumi_model

MAX_ITER = 200


def targets(side: str, ik: ArmIK, home: np.ndarray, n: int, rng: np.random.Generator) -> list:
    """(position, rotation) targets: ``n`` reachable, then ``n`` out of reach."""
    out = []
    for _ in range(n):
        q = np.clip(home + rng.uniform(-0.6, 0.6, len(home)), ik.lower, ik.upper)
        tcp = arm_fk(side, q).tcp  # type: ignore[arg-type]
        out.append((tcp[:3, 3].copy(), tcp[:3, :3].copy()))
    for _ in range(n):
        p = np.array([rng.uniform(0.8, 1.5), rng.uniform(-0.5, 0.5), rng.uniform(0.0, 0.5)])
        out.append((p, np.eye(3)))
    return out


def run(ik: ArmIK, data: mujoco.MjData, goals: list, stall: bool) -> tuple[list, float]:
    """Solve every goal; the results and the wall time."""
    kw: dict[str, Any] = {} if stall else {"stall_iters": None}
    t0 = time.perf_counter()
    res = [ik.solve(data, p, r, max_iter=MAX_ITER, **kw) for p, r in goals]
    return res, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    model = load_yumi_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    rows = []
    for side in ("right", "left"):
        names = arm_names(side)
        speeds = [j.max_speed for j in arm_joints(side)]
        ik = ArmIK(model, names.tcp_site, names.joints, speeds)
        goals = targets(side, ik, ik.q(data), a.targets, np.random.default_rng(a.seed))
        stalled, t_stall = run(ik, data, goals, True)
        full, t_full = run(ik, data, goals, False)
        same = [
            s.converged == f.converged and (not f.converged or np.array_equal(s.q, f.q))
            for s, f in zip(stalled, full, strict=True)
        ]
        rows.append(
            {
                "arm": side,
                "solves": len(goals),
                "converged": int(sum(f.converged for f in full)),
                "same_answer": int(sum(same)),
                "solves_per_s": {"stall_test": len(goals) / t_stall, "none": len(goals) / t_full},
                "mean_iterations": {
                    "stall_test": float(np.mean([s.iterations for s in stalled])),
                    "none": float(np.mean([f.iterations for f in full])),
                },
            }
        )
    print(json.dumps({"bench": "ik_solve", "max_iter": MAX_ITER, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
