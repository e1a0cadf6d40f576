"""The demo's simulation step: the DMG expert solves a regrasp task in YumiInHand-v0 on video."""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.atomic import atomic_path

#: Render one frame every this many physics steps during a primitive.
FRAME_EVERY = 40
#: Frames per second of the video.
FPS = 20
#: Video frame size (width, height), pixels.
VIDEO_SIZE = (640, 480)
#: The main view: the MJCF camera of the whole dual-arm scene.
MAIN_CAMERA = "overview"
#: The close-up inset (width, height), pixels, its margin and frame width, pixels.
INSET_SIZE = (240, 180)
INSET_MARGIN = 8
INSET_BORDER = 2
#: Corners of :func:`compose`, and the inset's: over the table's front corner and the
#: floor, clear of the arms.
CORNERS = ("top-left", "top-right", "bottom-left", "bottom-right")
INSET_CORNER = "bottom-left"
#: The close-up's free camera, looking at the object's centre: distance (m), azimuth and
#: elevation (deg, MuJoCo's free-camera convention: azimuth 180 looks along -x, at the
#: robot's front).
CLOSEUP_VIEW = (0.24, 160.0, -25.0)
#: Shadow map size and multisampling of the demo's renderers, and no floor reflection:
#: under software rendering (EGL without a GPU) they keep a 640 x 480 frame with its
#: close-up as cheap as the former 320 x 320 frame (docs/cli.md#demo).
SHADOW_SIZE = 2048
OFFSCREEN_SAMPLES = 0

Frame = npt.NDArray[np.uint8]
#: Regrasp-task seed per object that the expert solves (``dmg-gym rollouts --object NAME
#: --task regrasp --episodes 20 --seed 0 --json``, see docs/results/expert.md); other objects: 0.
DEMO_SEEDS = {"two-posts": 1, "stairs": 2, "box": 1}


#: In-hand-task seed per object that the expert solves with ``pusher="support"``
#: (``bench/bench_expert.py --pusher support``); other objects: 0.
SUPPORT_DEMO_SEEDS: dict[str, int] = {}


def demo_seed(name: str, seed: int | None, pusher: str = "arm") -> int:
    """The demo's task seed: ``seed`` if given, else the object's solved seed."""
    if seed is not None:
        return seed
    return (DEMO_SEEDS if pusher == "arm" else SUPPORT_DEMO_SEEDS).get(name, 0)


def compose(
    main: npt.ArrayLike,
    inset: npt.ArrayLike,
    corner: str = INSET_CORNER,
    margin: int = INSET_MARGIN,
    border: int = INSET_BORDER,
    border_rgb: tuple[int, int, int] = (255, 255, 255),
) -> Frame:
    """Picture in picture: ``inset`` in a frame in a corner of ``main``.

    Args:
        main: (H, W, 3) uint8 frame.
        inset: (h, w, 3) uint8 frame; with its frame and margin it must fit into ``main``.
        corner: ``top-left``, ``top-right``, ``bottom-left`` or ``bottom-right``.
        margin: Pixels between the frame and the main frame's edges.
        border: Width of the frame around the inset, pixels.
        border_rgb: Colour of the frame.

    Returns:
        A new (H, W, 3) uint8 frame.

    Raises:
        ValueError: The frames are not (., ., 3), the corner is unknown or the inset does
            not fit.
    """
    out = np.array(main, dtype=np.uint8, copy=True)
    small = np.asarray(inset, dtype=np.uint8)
    if out.ndim != 3 or out.shape[2] != 3 or small.ndim != 3 or small.shape[2] != 3:
        raise ValueError(f"frames must be (H, W, 3), got {out.shape} and {small.shape}")
    if corner not in CORNERS:
        raise ValueError(f"corner must be one of {', '.join(CORNERS)}, got {corner!r}")
    (big_h, big_w), (h, w) = out.shape[:2], small.shape[:2]
    pad = margin + border
    if h + 2 * pad > big_h or w + 2 * pad > big_w:
        raise ValueError(f"an inset of {w} x {h} px does not fit into {big_w} x {big_h}")
    vertical, horizontal = corner.split("-")
    top = pad if vertical == "top" else big_h - pad - h
    left = pad if horizontal == "left" else big_w - pad - w
    out[top - border : top + h + border, left - border : left + w + border] = border_rgb
    out[top : top + h, left : left + w] = small
    return out


class DemoRenderer:
    """The demo's frames: the whole scene with a close-up of the grasp, picture in picture.

    Main view: the MJCF camera :data:`MAIN_CAMERA` at :data:`VIDEO_SIZE`; inset: a free
    ``mujoco.MjvCamera`` at :data:`CLOSEUP_VIEW` that follows the object's centre (so it
    keeps the grasp in view through a handover), without shadows. Neither view renders the
    floor's reflection. The MJCF is unchanged; ``model``'s shadow map size and offscreen
    multisampling are set to :data:`SHADOW_SIZE` and :data:`OFFSCREEN_SAMPLES` (rendering
    only, the physics is untouched).

    Args:
        model: The env's ``MjModel``.
        data: The env's ``MjData``.
        object_body: Body id of the object.
    """

    def __init__(self, model: Any, data: Any, object_body: int) -> None:
        import mujoco

        model.vis.quality.shadowsize = SHADOW_SIZE
        model.vis.quality.offsamples = OFFSCREEN_SAMPLES
        self.data = data
        self.object_body = int(object_body)
        self.main = mujoco.Renderer(model, height=VIDEO_SIZE[1], width=VIDEO_SIZE[0])
        self.inset = mujoco.Renderer(model, height=INSET_SIZE[1], width=INSET_SIZE[0])
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance, self.camera.azimuth, self.camera.elevation = CLOSEUP_VIEW
        self._flags = mujoco.mjtRndFlag

    def render(self) -> Frame:
        """The composed (480, 640, 3) uint8 frame of the current state."""
        self.main.update_scene(self.data, camera=MAIN_CAMERA)
        self.main.scene.flags[self._flags.mjRND_REFLECTION] = False
        main = self.main.render()
        self.camera.lookat[:] = self.data.xpos[self.object_body]
        self.inset.update_scene(self.data, camera=self.camera)
        self.inset.scene.flags[self._flags.mjRND_REFLECTION] = False
        self.inset.scene.flags[self._flags.mjRND_SHADOW] = False
        return compose(main, self.inset.render())

    def close(self) -> None:
        """Free both renderers' GL contexts."""
        self.main.close()
        self.inset.close()


def _record_frames(
    env: Any, frames: list[Any], max_frames: int, render: Callable[[], Any] | None = None
) -> None:
    """Wrap the env's Cartesian tracker so that every FRAME_EVERY-th physics step renders.

    Both ways the tracker runs the physics are wrapped: :meth:`ArmTracker.step` (one
    control period of ``tracker.physics_steps`` steps) and :meth:`ArmTracker.hold` (a
    wait, split where a frame falls due). ``render`` makes a frame (default
    ``env.render``).
    """
    render = render or env.render
    tracker = env.unwrapped.ctl.tracker
    inner_step, inner_hold = tracker.step, tracker.hold
    since = [0]  # physics steps since the last frame

    def advanced(n: int) -> None:
        since[0] += n
        if since[0] >= FRAME_EVERY:
            since[0] -= FRAME_EVERY
            if len(frames) < max_frames:
                frames.append(np.asarray(render()).copy())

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


def simulate(
    name: str, out_dir: Path, seed: int | None, max_frames: int = 900, pusher: str = "arm"
) -> list[str]:
    """Execute a seeded regrasp task of ``name`` with the DMG expert; report lines.

    Writes ``<name>-expert.mp4`` (or .gif; 640 x 480, the scene with a close-up of the
    grasp, :class:`DemoRenderer`) and ``<name>-expert-plan.png`` (the expert's first plan)
    into ``out_dir``. ``pusher="support"``: an in-hand task with the fixed support as the
    pusher (the paper's single-arm experiment, VII-B), written as
    ``<name>-support-expert.mp4`` / ``-plan.png``.
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    seed = demo_seed(name, seed, pusher)
    task = "regrasp" if pusher == "arm" else "in-hand"
    stem = f"{name}-expert" if pusher == "arm" else f"{name}-support-expert"
    extra: dict[str, Any] = {} if pusher == "arm" else {"pusher": pusher}
    import gymnasium as gym

    import dmg_gym  # noqa: F401
    from planners.expert.policy import RUNNING, DmgExpertPolicy
    from planners.viz.plan_plot import plot_plan

    env = gym.make("dmg_gym/YumiInHand-v0", object=name, task=task, **extra)
    renderer: DemoRenderer | None = None
    try:
        expert = DmgExpertPolicy(env)
        obs, _ = env.reset(seed=seed)
        u: Any = env.unwrapped
        renderer = DemoRenderer(u.model, u.data, u.object_body)
        frames: list[Any] = [renderer.render()]
        _record_frames(env, frames, max_frames, renderer.render)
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
        frames.append(renderer.render())
        video = write_video(frames, out_dir / f"{stem}.mp4")
    finally:
        if renderer is not None:
            renderer.close()
        env.close()
    ep = expert.episodes[0]
    plan_path = out_dir / f"{stem}-plan.png"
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
        f"Simulated: YumiInHand-v0 {name!r} {task} task (seed {seed}"
        + ("" if pusher == "arm" else ", pusher support")
        + "); the expert's first "
        f"plan was {summ['first_plan'] or 'none'}, {summ['plans']} plan(s), {steps} primitive "
        f"step(s): {'SOLVED' if ok else 'not solved'} ({why}); "
        f"{err}.",
        f"  video:        {video} ({len(frames)} frames, {VIDEO_SIZE[0]} x {VIDEO_SIZE[1]}, "
        "close-up of the grasp bottom left)",
        f"  expert plan:  {plan_path if plan_path.exists() else '(none)'}",
        f"Next: dmg-gym rollouts --object {name} --task {task}"
        + ("" if pusher == "arm" else " --pusher support")
        + " --episodes 20 --json",
    ]
