"""The mesh-level holdability test: known answers on shapes whose grasps are easy to see."""

from __future__ import annotations

import pytest
import trimesh

from planners.errors import InvalidParameterError, UnholdableObjectError
from planners.mesh.holdable import HoldLimits, hold_check, require_holdable
from planners.mesh.objects import BUILTIN_OBJECTS, load_builtin


def _cube(side_m: float) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=[side_m] * 3)


@pytest.mark.parametrize("name", BUILTIN_OBJECTS)
def test_every_builtin_is_holdable(name: str) -> None:
    check = hold_check(load_builtin(name))
    assert check.holdable and check.reason == "" and check.holdable_pairs > 0


def test_cube_is_holdable_up_to_the_opening() -> None:
    # a cube is held across two opposite faces, side apart; near an edge the rest of it
    # lies in front of the fingers: only the 45 mm opening limits it
    assert hold_check(_cube(0.044)).holdable
    big = hold_check(_cube(0.050))
    assert not big.holdable and big.pairs > 0 and big.pairs_in_range == 0
    assert "too big" in big.reason and "50 mm apart" in big.reason and "45 mm" in big.reason
    assert big.max_scale == pytest.approx(0.045 / 0.050, rel=1e-6)
    assert "scaled by 0.9 or less" in big.reason


def test_tetrahedron_has_no_pair_of_faces() -> None:
    # face normals of a regular tetrahedron are 109.5 deg apart: none within 23.6 deg of
    # opposite
    tet = trimesh.Trimesh(
        [[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]],
        [[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]],
    )
    tet.apply_scale(0.015)
    trimesh.repair.fix_normals(tet)
    check = hold_check(tet)
    assert not check.holdable and check.pairs == 0 and check.max_scale == 0.0
    assert "no pair of faces" in check.reason and "23.6 deg" in check.reason


def test_thin_bar_between_big_blocks_reaches_into_the_gripper() -> None:
    # a 20 x 20 mm bar between two 80 mm cubes: only the bar fits the opening, and from
    # the bar's centre line the cubes reach 40 - 10 = 30 mm behind the fingertips, over
    # the 23.5 mm to the gripper base
    a = _cube(0.08)
    a.apply_translation([-0.065, 0.0, 0.0])
    b = _cube(0.08)
    b.apply_translation([0.065, 0.0, 0.0])
    bar = trimesh.creation.box(extents=[0.06, 0.02, 0.02])
    dumbbell = trimesh.boolean.union([a, b, bar], engine="manifold")
    check = hold_check(dumbbell)
    assert not check.holdable and check.pairs_in_range > 0
    assert "too big to hold in the fingers" in check.reason
    assert "at least 30 mm behind" in check.reason and "23.5 mm" in check.reason
    assert check.max_scale == pytest.approx(0.0235 / 0.030, rel=0.02)


def test_limits_change_the_answer_and_are_validated() -> None:
    cube = _cube(0.040)
    assert hold_check(cube).holdable
    assert not hold_check(cube, HoldLimits(max_opening_m=0.035)).holdable
    thin = trimesh.creation.box(extents=[0.02, 0.02, 0.002])
    # across 2 mm (under 3 mm) or 20 mm (in range): the 20 mm faces are 2 mm strips
    assert hold_check(thin).holdable
    assert not hold_check(thin, HoldLimits(max_opening_m=0.015)).holdable
    with pytest.raises(InvalidParameterError, match="min_opening_m"):
        HoldLimits(min_opening_m=0.05)
    with pytest.raises(InvalidParameterError, match="delta_c"):
        HoldLimits(delta_c=0.0)


def test_deterministic_and_require_holdable_is_one_line() -> None:
    mug = load_builtin("mug")
    assert hold_check(mug) == hold_check(mug)
    with pytest.raises(UnholdableObjectError) as info:
        require_holdable(_cube(0.12), "crate")
    message = str(info.value)
    assert "\n" not in message and message.startswith("the YuMi gripper cannot hold 'crate'")
    assert "120 mm apart" in message and "units" in message
