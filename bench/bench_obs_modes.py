"""Cost of the camera observations: env speed per ``obs_mode`` and the render cost per call.

YumiPush-v0: env steps/s of ``obs_mode`` state, rgb and rgbd side by side, the three envs
stepped with the same seeded random actions in alternating blocks (a drift of the host's
speed during the run stays out of their ratios; resets are not timed). YumiInHand-v0, where
a step is a whole primitive: seconds per step of the same executed translations and
rotations (found by the feasibility queries on seeded resets) in each mode, the modes taking
turns per primitive, and the render cost of such a step's images alone; rendering never
changes the simulation, so each mode runs the very same physics (checked). Then the render
cost of one observation's images (:meth:`dmg_gym.envs.common.cameras.CameraRig.images`) per
mode and image size, and at 128 x 128 with the shadows and reflections the rig turns off.
Prints one JSON object. Run: ``MUJOCO_GL=egl python bench/bench_obs_modes.py [--steps N]
[--block B] [--primitives K] [--render-calls C]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import dmg_gym  # noqa: F401
from dmg_gym.envs.common.cameras import OBS_MODES

PUSH, INHAND = "dmg_gym/YumiPush-v0", "dmg_gym/YumiInHand-v0"
#: Image sizes of the render-cost table, pixels (square).
SIZES = (64, 128, 256)


def _commit() -> str:
    root = Path(__file__).resolve().parents[1]
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=root
        )
    except OSError:
        return "unknown"
    return out.stdout.strip() or "unknown"


def push_rates(steps: int, block: int) -> dict[str, Any]:
    """YumiPush-v0 env steps/s per obs mode, the modes stepped in alternating blocks."""
    envs = {m: gym.make(PUSH, obs_mode=m) for m in OBS_MODES}
    space = envs["state"].action_space
    space.seed(0)
    actions = [space.sample() for _ in range(steps)]
    seconds = dict.fromkeys(OBS_MODES, 0.0)
    resets = dict.fromkeys(OBS_MODES, 0)
    for env in envs.values():
        env.reset(seed=0)
    for start in range(0, steps, block):
        for mode, env in envs.items():
            for a in actions[start : start + block]:
                t0 = time.perf_counter()
                _, _, term, trunc, _ = env.step(a)
                seconds[mode] += time.perf_counter() - t0
                if term or trunc:
                    env.reset()
                    resets[mode] += 1
    for env in envs.values():
        env.close()
    state_rate = steps / seconds["state"]
    return {
        mode: {
            "env_steps_per_s": steps / seconds[mode],
            "ms_per_step": 1e3 * seconds[mode] / steps,
            "relative_to_state": (steps / seconds[mode]) / state_rate,
            "resets_not_timed": resets[mode],
        }
        for mode in OBS_MODES
    }


def _primitives(k: int) -> list[tuple[int, dict[str, Any]]]:
    """Up to ``k`` (seed, action) pairs each of an executable translation and rotation."""
    env = gym.make(INHAND)
    u = env.unwrapped
    directions = [np.array([0.0, np.sin(a), np.cos(a)]) for a in np.radians(range(-90, 91, 30))]
    found: list[tuple[int, dict[str, Any]]] = []
    for kind in (0, 1):
        n, seed = 0, 0
        while n < k and seed < 200:
            env.reset(seed=seed)
            t = next((0.02 * d for d in directions if u.translation_feasible(0.02 * d)), None)
            ok = t is not None if kind == 0 else u.rotation_feasible(0.3)
            if ok:
                found.append(
                    (
                        seed,
                        {
                            "type": kind,
                            "translation_m": np.zeros(3) if t is None else t,
                            "rotation_rad": np.array([0.3]),
                            "regrasp": np.zeros(16),
                        },
                    )
                )
                n += 1
            seed += 1
    env.close()
    return found


def inhand_seconds(k: int) -> dict[str, Any]:
    """YumiInHand-v0 seconds per step (one executed primitive) per obs mode."""
    prims = _primitives(k)
    envs = {m: gym.make(INHAND, obs_mode=m) for m in OBS_MODES}
    times: dict[str, list[float]] = {m: [] for m in OBS_MODES}
    achieved: dict[str, list[np.ndarray]] = {m: [] for m in OBS_MODES}
    renders: dict[str, list[float]] = {m: [] for m in OBS_MODES}
    for i, (seed, action) in enumerate(prims):
        order = OBS_MODES[i % 3 :] + OBS_MODES[: i % 3]  # each mode goes first in turn
        for mode in order:
            env = envs[mode]
            env.reset(seed=seed)
            t0 = time.perf_counter()
            obs, *_ = env.step({key: np.copy(v) for key, v in action.items()})
            times[mode].append(time.perf_counter() - t0)
            achieved[mode].append(obs["achieved_goal"])
            if mode != "state":  # the images of this step once more, alone
                u = env.unwrapped
                t0 = time.perf_counter()
                u.cameras.images(u.data)
                renders[mode].append(time.perf_counter() - t0)
    for env in envs.values():
        env.close()
    state = float(np.median(times["state"]))
    return {
        "primitives_timed": len(prims),
        "same_physics_in_every_mode": all(
            np.array_equal(a, b)
            for m in OBS_MODES
            for a, b in zip(achieved["state"], achieved[m], strict=True)
        ),
        **{
            mode: {
                "s_per_step_median": float(np.median(t)),
                "s_per_step_mean": float(np.mean(t)),
                "extra_s_per_step_median": float(np.median(t)) - state,
                "render_s_per_step_median": float(np.median(renders[mode]))
                if renders[mode]
                else 0.0,
            }
            for mode, t in times.items()
        },
    }


def _time_call(rig: Any, data: mujoco.MjData) -> float:
    t0 = time.perf_counter()
    rig.images(data)
    return time.perf_counter() - t0


def _gl_renderer() -> str:
    try:
        from OpenGL import GL

        return GL.glGetString(GL.GL_RENDERER).decode()
    except Exception as exc:  # no PyOpenGL or no current context: say so
        return f"unknown ({type(exc).__name__})"


def render_cost(calls: int) -> dict[str, Any]:
    """Median seconds of one observation's images per mode and size (YumiPush-v0 at reset).

    Every entry's renderer is made (and rendered thrice) first; then the entries take
    turns in blocks of ``calls // 3`` consecutive calls, three rounds, so a drift of the
    host's speed hits them alike while each block renders like one env (one GL context
    again and again: switching among the seven contexts call by call costs more).
    """
    from dmg_gym.envs.common.cameras import CameraRig

    env = gym.make(PUSH)
    env.reset(seed=0)
    u = env.unwrapped
    wrist = f"{u.holding_side}/wrist_cam"
    rigs: dict[str, Any] = {}
    for size in SIZES:
        for mode in ("rgb", "rgbd"):
            rigs[f"{mode}_{size}x{size}"] = CameraRig(u.model, mode, size, size, wrist)
    shadowed = CameraRig(u.model, "rgb", 128, 128, wrist)
    r = shadowed.renderer()
    r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = True
    r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = True
    rigs["rgb_128x128_with_shadows_and_reflections"] = shadowed
    for rig in rigs.values():  # GL context and shader set-up: not timed
        for _ in range(3):
            rig.images(u.data)
    gl = _gl_renderer()
    times: dict[str, list[float]] = {k: [] for k in rigs}
    for _ in range(3):
        for key, rig in rigs.items():
            times[key].extend(_time_call(rig, u.data) for _ in range(max(1, calls // 3)))
    for rig in rigs.values():
        rig.close()
    env.close()
    return {
        "gl_renderer": gl,
        **{
            key: {
                "s_per_call_median": float(np.median(t)),
                "renders_per_call": 4 if key.startswith("rgbd") else 2,
            }
            for key, t in times.items()
        },
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=1000, help="YumiPush-v0 steps per mode")
    p.add_argument("--block", type=int, default=100, help="steps per alternating block")
    p.add_argument("--primitives", type=int, default=3, help="of each kind, YumiInHand-v0")
    p.add_argument("--render-calls", type=int, default=30, help="timed calls per entry")
    args = p.parse_args()
    report = {
        "commit": _commit(),
        "machine": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "mujoco": mujoco.__version__,
        "gymnasium": gym.__version__,
        "MUJOCO_GL": os.environ.get("MUJOCO_GL"),
        "camera_size": [128, 128],
        "YumiPush-v0": push_rates(args.steps, args.block),
        "YumiInHand-v0": inhand_seconds(args.primitives),
        "render_cost_per_call": render_cost(args.render_calls),
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
