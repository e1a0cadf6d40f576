"""The demo's simulation step: the DMG expert solves a regrasp task in YumiInHand-v0 on video."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from planners.atomic import atomic_path

#: Render one frame every this many physics steps during a primitive.
FRAME_EVERY = 40
#: Frames per second of the video.
FPS = 20
#: Regrasp-task seed per object that the expert solves (``dmg-gym rollouts --object NAME
#: --task regrasp --episodes 20 --seed 0 --json``, see docs/results/expert.md); other objects: 0.
DEMO_SEEDS = {"two-posts": 1, "stairs": 2, "box": 1}


def demo_seed(name: str, seed: int | None) -> int:
    """The demo's task seed: ``seed`` if given, else the object's solved seed."""
    return seed if seed is not None else DEMO_SEEDS.get(name, 0)


def _record_frames(env: Any, frames: list[Any], max_frames: int) -> None:
    """Wrap the env's Cartesian tracker so that every FRAME_EVERY-th physics step renders.

    Both ways the tracker runs the physics are wrapped: :meth:`ArmTracker.step` (one
    control period of ``tracker.physics_steps`` steps) and :meth:`ArmTracker.hold` (a
    wait, split where a frame falls due).
    """
    tracker = env.unwrapped.ctl.tracker
    inner_step, inner_hold = tracker.step, tracker.hold
    since = [0]  # physics steps since the last frame

    def advanced(n: int) -> None:
        since[0] += n
        if since[0] >= FRAME_EVERY:
            since[0] -= FRAME_EVERY
            if len(frames) < max_frames:
                frames.append(np.asarray(env.render()).copy())

    def step(*args: Any, **kwargs: Any) -> Any:
        out = inner_step(*args, **kwargs)
        advanced(int(getattr(tracker, "physics_steps", 1)))
        return out

    def hold(physics_steps: int) -> None:
        left = int(physics_steps)
        while left > 0:
            n = min(left, FRAME_EVERY - since[0])
            inner_hold(n)
            advanced(n)
            left -= n

    tracker.step = step
    tracker.hold = hold


def write_video(frames: list[Any], path: Path) -> Path:
    """Write frames as MP4 (imageio-ffmpeg) or, failing that, a GIF; the path written."""
    import imageio.v2 as imageio

    try:
        with atomic_path(path) as tmp:
            imageio.mimwrite(tmp, frames, fps=FPS, macro_block_size=1)
        return path
    except Exception:  # no ffmpeg backend: fall back to GIF
        gif = path.with_suffix(".gif")
        with atomic_path(gif) as tmp_gif:
            imageio.mimwrite(tmp_gif, frames, duration=1.0 / FPS)
        return gif


def simulate(name: str, out_dir: Path, seed: int | None, max_frames: int = 900) -> list[str]:
    """Execute a seeded regrasp task of ``name`` with the DMG expert; report lines.

    Writes ``<name>-expert.mp4`` (or .gif) and ``<name>-expert-plan.png`` (the expert's
    first plan) into ``out_dir``.
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    seed = demo_seed(name, seed)
    import gymnasium as gym

    import dmg_gym  # noqa: F401
    from planners.expert.policy import RUNNING, DmgExpertPolicy
    from planners.viz.plan_plot import plot_plan

    env = gym.make(
        "dmg_gym/YumiInHand-v0",
        object=name,
        task="regrasp",
        render_mode="rgb_array",
        width=320,
        height=320,
    )
    try:
        expert = DmgExpertPolicy(env)
        obs, _ = env.reset(seed=seed)
        frames: list[Any] = [np.asarray(env.render()).copy()]
        _record_frames(env, frames, max_frames)
        info: dict[str, Any] = {}
        steps, ended = 0, ""
        while True:
            action, status = expert.predict(obs)
            if int(status) != RUNNING:
                break
            obs, _, term, trunc, info = env.step(action)
            steps += 1
            if term or trunc:
                ended = "object dropped" if term else "episode truncated"
                break
        frames.append(np.asarray(env.render()).copy())
        video = write_video(frames, out_dir / f"{name}-expert.mp4")
    finally:
        env.close()
    ep = expert.episodes[0]
    plan_path = out_dir / f"{name}-expert-plan.png"
    if ep.first_plan is not None and ep.first_plan.kind != "infeasible":
        plot_plan(expert.ctx, ep.first_plan, plan_path)
    summ = expert.episode_summary()
    why = ended or f"{summ['status']}: {summ['reason']}"
    ok = bool(info.get("is_success", False))
    err = (
        f"final contact error {info['contact_error_m'] * 1e3:.1f} mm, angle error "
        f"{math.degrees(info['angle_error_rad']):.1f} deg"
        if info
        else "no step executed"
    )
    return [
        f"Simulated: YumiInHand-v0 {name!r} regrasp task (seed {seed}); the expert's first "
        f"plan was {summ['first_plan'] or 'none'}, {summ['plans']} plan(s), {steps} primitive "
        f"step(s): {'SOLVED' if ok else 'not solved'} ({why}); "
        f"{err}.",
        f"  video:        {video} ({len(frames)} frames)",
        f"  expert plan:  {plan_path if plan_path.exists() else '(none)'}",
        f"Next: dmg-gym rollouts --object {name} --task regrasp --episodes 20 --json",
    ]
