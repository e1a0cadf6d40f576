"""Finger angular components against independent analytic and brute-force answers."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest
import trimesh

from planners.dmg.angles import circular_runs
from planners.dmg.build import component_frames
from planners.dmg.finger import COLLISION_SPACING_PER_RADIUS, free_angle_masks, tangent_basis
from planners.dmg.params import DmgParams
from planners.dmg.sampling import sample_surface
from planners.dmg.segmentation import segment_surface
from planners.mesh.objects import load_builtin

PARAMS = DmgParams()  # 40 mm finger, 3 mm radius, 0.5 mm tolerance, 72 bins
R = PARAMS.finger_radius_m - PARAMS.collision_tolerance_m
# children of the collision samples cover the surface within this (module docstring)
RHO = PARAMS.finger_radius_m * COLLISION_SPACING_PER_RADIUS
# frame whose x is +z: phi = 0 points along +x, phi = 90 deg along +y
FRAME_UP = np.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]])

Boxes = list[tuple[tuple[float, float, float], tuple[float, float, float]]]


def _mesh(boxes_mm: Boxes) -> trimesh.Trimesh:
    parts = [trimesh.creation.box(bounds=np.array(b) * 1e-3) for b in boxes_mm]
    return parts[0] if len(parts) == 1 else trimesh.boolean.union(parts, engine="manifold")


def _masks(mesh: trimesh.Trimesh, contacts_mm: list[tuple[float, float, float]]) -> np.ndarray:
    s = sample_surface(mesh, 0.0015)
    order = np.arange(s.n_samples)
    groups = (order, np.array([0, s.n_samples]))  # one group: the broad phase is trivial
    c = np.array(contacts_mm) * 1e-3
    n = np.tile([0.0, 0, 1], (len(c), 1))
    frames = np.tile(FRAME_UP, (len(c), 1, 1))
    return free_angle_masks(c, n, frames, s, groups, PARAMS)


def _axis_to_boxes_distance(
    contact_m: npt.NDArray[np.float64], phi: float, boxes_mm: Boxes
) -> float:
    """Brute force: distance from the finger axis segment to the solid boxes."""
    c = contact_m + np.array([0, 0, PARAMS.finger_radius_m])
    d = np.array([math.cos(phi), math.sin(phi), 0.0])
    pts = c + np.linspace(0, PARAMS.finger_length_m, 4001)[:, None] * d
    best = np.inf
    for lo, hi in boxes_mm:
        q = np.clip(pts, np.array(lo) * 1e-3, np.array(hi) * 1e-3)
        best = min(best, float(np.linalg.norm(pts - q, axis=1).min()))
    return best


def _oracle(contact_mm: tuple[float, float, float], obstacles: Boxes) -> tuple[np.ndarray, ...]:
    """(surely blocked, surely free) bins by brute force; bins in between are not judged."""
    k = PARAMS.n_angles
    dist = np.array(
        [
            _axis_to_boxes_distance(
                np.array(contact_mm) * 1e-3, i * PARAMS.angle_res_rad, obstacles
            )
            for i in range(k)
        ]
    )
    return dist < R - RHO - 1e-5, dist >= R


def test_flat_face_keeps_every_angle() -> None:
    m = _masks(_mesh([((0, 0, 0), (100, 100, 10))]), [(50, 50, 10)])
    assert m.all()


def test_overhanging_an_edge_is_free() -> None:
    # 60 x 40 x 30 box; contacts 2 mm and 10 mm from the +x edge of the top face
    m = _masks(_mesh([((0, 0, 0), (60, 40, 30))]), [(58, 20, 30), (50, 20, 30), (30, 20, 30)])
    assert m.all()


@pytest.mark.parametrize("gap_mm", [20.0, 10.0, 7.0])
def test_wall_blocks_exactly_the_angles_reaching_it(gap_mm: float) -> None:
    wall_x = 60.0
    floor = ((0.0, 0.0, 0.0), (100.0, 100.0, 10.0))
    wall = ((wall_x, 0.0, 10.0), (wall_x + 10.0, 100.0, 40.0))  # 30 mm > 2r tall
    contact = (wall_x - gap_mm, 50.0, 10.0)
    m = _masks(_mesh([floor, wall]), [contact])[0]
    # analytic: the segment from the tip centre along phi gets within
    # D - l*max(cos phi, 0) of the wall plane; blocked iff that is < R (end cap included)
    phi = np.arange(PARAMS.n_angles) * PARAMS.angle_res_rad
    gap = gap_mm * 1e-3 - PARAMS.finger_length_m * np.maximum(np.cos(phi), 0.0)
    expected_blocked = gap < R
    sure = (gap < R - RHO) | (gap >= R)
    assert sure.all(), "choose a gap whose bins are all clear-cut"
    np.testing.assert_array_equal(~m, expected_blocked)
    # the blocked angles are one run centred on the wall direction (bin 0)
    runs = circular_runs(~m)
    assert len(runs) == 1 and 0 in runs[0]


def test_touching_a_wall_blocks_everything() -> None:
    floor = ((0.0, 0.0, 0.0), (100.0, 100.0, 10.0))
    wall = ((60.0, 0.0, 10.0), (70.0, 100.0, 40.0))
    m = _masks(_mesh([floor, wall]), [(58.5, 50.0, 10.0)])  # tip centre 1.5 mm from it
    assert not m.any()


def test_obstacle_just_below_360_blocks_across_the_wrap() -> None:
    floor = ((0.0, 0.0, 0.0), (100.0, 100.0, 10.0))
    # a 4 x 4 mm post centred 25 mm away at -8 deg (352 deg)
    cx, cy = 50 + 25 * math.cos(math.radians(-8)), 50 + 25 * math.sin(math.radians(-8))
    post = ((cx - 2, cy - 2, 10.0), (cx + 2, cy + 2, 30.0))
    m = _masks(_mesh([floor, post]), [(50.0, 50.0, 10.0)])[0]
    blocked, free = _oracle((50.0, 50.0, 10.0), [post])
    assert not (m & blocked).any() and m[free].all()
    assert not m[71] and not m[70]  # 355 and 350 deg
    assert not m[0], "bin 0 is the neighbour of bin 71: the post reaches it"
    runs = circular_runs(~m)
    assert len(runs) == 1 and 0 in runs[0] and 71 in runs[0]
    free_runs = circular_runs(m)
    assert len(free_runs) == 1


def test_two_posts_gap_keeps_only_the_gap_directions() -> None:
    boxes: Boxes = [
        ((0, 0, 0), (100, 80, 20)),
        ((0, 30, 20), (20, 50, 50)),
        ((50, 30, 20), (70, 50, 50)),
    ]
    contact = (35.0, 40.0, 20.0)
    m = _masks(_mesh(boxes), [contact])[0]
    blocked, free = _oracle(contact, boxes[1:])
    assert not (m & blocked).any() and m[free].all()
    runs = circular_runs(m)
    assert len(runs) == 2
    deg = [set((r * PARAMS.angle_res_deg).astype(int).tolist()) for r in runs]
    assert any(90 in d for d in deg) and any(270 in d for d in deg)
    for d in deg:  # only along +-y: within 45 deg of it (the posts are 20 mm long in y)
        assert all(min(abs(a - 90), abs(a - 270)) <= 45 for a in d)


def test_random_points_match_brute_force_distance() -> None:
    # single points: the blocked set equals {phi : dist(point, axis) < R}
    rng = np.random.default_rng(0)
    from planners.dmg.kernels.bins import blocked_half_width, mark_point

    length = PARAMS.finger_length_m
    res = PARAMS.angle_res_rad
    pts = rng.uniform([-0.05, -0.05, -0.001], [0.05, 0.05, 0.004], size=(400, 3))
    # contact at origin with normal +z: tip centre at (0, 0, r); heights relative to it
    rel = pts - np.array([0, 0, PARAMS.finger_radius_m])
    got = np.zeros((len(pts), 72), dtype=bool)
    for i, (x, y, w) in enumerate(rel):
        words = np.array([2**64 - 1, 2**8 - 1], dtype=np.uint64)  # bins 0..71 free
        mark_point(words, x, y, w, R**2, length, res, 72, math.nan)
        bits = np.unpackbits(words.view(np.uint8), bitorder="little")[:72]
        got[i] = bits == 0
    phi = np.arange(72) * res
    d = np.stack([np.cos(phi), np.sin(phi), np.zeros(72)], 1)
    t = np.clip(rel @ d.T, 0.0, length)  # (P, K)
    dist = np.linalg.norm(rel[:, None, :] - t[..., None] * d[None], axis=2)
    expected = dist < R
    near = np.abs(dist - R) < 1e-9
    assert expected[~near].any() and not expected[~near].all()
    assert np.array_equal(got[~near], expected[~near])
    assert blocked_half_width(1.0, 0.0, length) == -1.0


def test_wrap_around_run_in_the_bit_set() -> None:
    # a run across bin 0 and across the 64-bit word boundary clears exactly those bins
    from planners.dmg.kernels.bins import any_in_arc, clear_arc

    words = np.array([2**64 - 1, 2**8 - 1], dtype=np.uint64)
    clear_arc(words, 60, 20, 72)  # bins 60..71 and 0..7
    bits = np.unpackbits(words.view(np.uint8), bitorder="little")[:72].astype(bool)
    expected = np.ones(72, dtype=bool)
    expected[60:] = False
    expected[:8] = False
    np.testing.assert_array_equal(bits, expected)
    assert not any_in_arc(words, 62, 18, 72)
    assert any_in_arc(words, 62, 19, 72)  # reaches bin 8
    assert any_in_arc(words, 59, 1, 72) and not any_in_arc(words, 60, 1, 72)


def test_masks_do_not_depend_on_the_thread_split(monkeypatch: pytest.MonkeyPatch) -> None:
    import planners.dmg.finger as finger

    mesh = load_builtin("mug")
    s = sample_surface(mesh, 0.004)
    seg = segment_surface(s, 0.02)
    frames = component_frames(seg.normals)
    args = (seg.contacts, seg.normals, frames, s, (seg.order, seg.ptr), PARAMS)
    monkeypatch.setattr(finger, "_PARALLEL_MIN_CONTACTS", 10**9)
    serial = finger.free_angle_masks(*args)
    monkeypatch.setattr(finger, "_PARALLEL_MIN_CONTACTS", 1)
    threaded = finger.free_angle_masks(*args)
    assert 0 < serial.sum() < serial.size
    np.testing.assert_array_equal(serial, threaded)


def test_tangent_basis_is_the_frame_when_normal_is_x() -> None:
    u, v = tangent_basis(FRAME_UP[None, 0], FRAME_UP[None])
    np.testing.assert_allclose(u[0], FRAME_UP[1])
    np.testing.assert_allclose(v[0], FRAME_UP[2])
    # tilted normal: still orthonormal and right-handed
    n = np.array([[0.0, 0.6, 0.8]])
    u, v = tangent_basis(n, FRAME_UP[None])
    np.testing.assert_allclose(np.cross(n, u), v, atol=1e-12)
    assert abs(float((u * n).sum())) < 1e-12
