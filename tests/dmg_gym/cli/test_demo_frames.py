"""The demo's frames: rendered every FRAME_EVERY physics steps, composed picture in picture."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from dmg_gym.cli._demo_sim import (
    CORNERS,
    FRAME_EVERY,
    INSET_BORDER,
    INSET_CORNER,
    INSET_MARGIN,
    INSET_SIZE,
    VIDEO_SIZE,
    _record_frames,
    compose,
)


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


def _frames() -> tuple[np.ndarray, np.ndarray]:
    main = np.full((VIDEO_SIZE[1], VIDEO_SIZE[0], 3), 10, np.uint8)
    inset = np.full((INSET_SIZE[1], INSET_SIZE[0], 3), 200, np.uint8)
    inset[0, 0] = (1, 2, 3)  # marks the inset's top-left pixel
    return main, inset


def test_the_composed_frame_is_640_by_480_with_the_framed_inset_bottom_left() -> None:
    main, inset = _frames()
    out = compose(main, inset)
    assert INSET_CORNER == "bottom-left"
    assert out.shape == (480, 640, 3) and out.dtype == np.uint8
    w, h = INSET_SIZE
    pad = INSET_MARGIN + INSET_BORDER
    top, left = 480 - pad - h, pad
    assert np.array_equal(out[top : top + h, left : left + w], inset)
    ring = out[
        top - INSET_BORDER : top + h + INSET_BORDER, left - INSET_BORDER : left + w + INSET_BORDER
    ]
    assert np.all(ring[0] == 255) and np.all(ring[-1] == 255) and np.all(ring[:, 0] == 255)
    outside = np.ones(out.shape[:2], bool)
    outside[top - INSET_BORDER : top + h + INSET_BORDER, : left + w + INSET_BORDER] = False
    assert np.all(out[outside] == 10)  # the rest of the main view is untouched
    assert np.all(main == 10)  # and the input is not modified


@pytest.mark.parametrize("corner", CORNERS)
def test_each_corner_puts_the_inset_margin_and_frame_from_its_edges(corner: str) -> None:
    main, inset = _frames()
    out = compose(main, inset, corner=corner, margin=5, border=1)
    ys, xs = np.nonzero(np.all(out == (1, 2, 3), axis=2))
    y, x = int(ys[0]), int(xs[0])
    h, w = inset.shape[:2]
    assert y == (6 if corner.startswith("top") else 480 - 6 - h)
    assert x == (6 if corner.endswith("left") else 640 - 6 - w)


def test_an_inset_that_does_not_fit_or_a_bad_corner_is_refused() -> None:
    main, inset = _frames()
    with pytest.raises(ValueError, match="does not fit"):
        compose(main[:100], inset)
    with pytest.raises(ValueError, match="corner"):
        compose(main, inset, corner="middle")
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        compose(main[..., 0], inset)
