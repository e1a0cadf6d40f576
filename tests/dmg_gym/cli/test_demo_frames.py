"""The demo's frame recorder renders every FRAME_EVERY physics steps, in motions and waits."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from dmg_gym.cli._demo_sim import FRAME_EVERY, _record_frames


class _Tracker:
    """Counts the physics steps its ``step`` (one 2-step period) and ``hold`` run."""

    physics_steps = 2

    def __init__(self) -> None:
        self.steps = 0

    def step(self, twists: object = None) -> None:
        self.steps += self.physics_steps

    def hold(self, physics_steps: int) -> None:
        self.steps += physics_steps


def test_frames_fall_every_frame_every_physics_steps() -> None:
    tracker = _Tracker()
    rendered_at: list[int] = []

    def render() -> np.ndarray:
        rendered_at.append(tracker.steps)
        return np.zeros((2, 2, 3), np.uint8)

    env = SimpleNamespace(unwrapped=SimpleNamespace(ctl=SimpleNamespace(tracker=tracker)))
    env.render = render
    frames: list[np.ndarray] = []
    _record_frames(env, frames, max_frames=100)
    for _ in range(30):  # 60 physics steps
        tracker.step()
    tracker.hold(3 * FRAME_EVERY + 5)
    tracker.step()
    total = 60 + 3 * FRAME_EVERY + 5 + 2
    assert tracker.steps == total
    assert rendered_at == [FRAME_EVERY * k for k in range(1, total // FRAME_EVERY + 1)]
    assert len(frames) == len(rendered_at)
