"""Built-in objects: exact geometry of objects.md, watertight, fresh copies."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from planners.errors import UnknownObjectError
from planners.mesh.objects import (
    BUILTIN_OBJECTS,
    builtin_boxes,
    describe_builtin,
    is_builtin,
    load_builtin,
)

# (volume mm^3, bounds mm) known from objects.md (boxes) or from the closed-form solids.
EXPECTED = {
    "stairs": (36_000.0, [[0, 0, 0], [50, 50, 40]]),
    "two-posts": (184_000.0, [[0, 0, 0], [100, 80, 50]]),
    "box": (72_000.0, [[0, 0, 0], [60, 40, 30]]),
}


@pytest.mark.parametrize("name", BUILTIN_OBJECTS)
def test_builtin_is_clean_watertight_single_body(name: str) -> None:
    mesh = load_builtin(name)
    assert isinstance(mesh, trimesh.Trimesh)
    assert mesh.is_watertight
    assert mesh.is_winding_consistent
    assert mesh.volume > 0  # outward normals
    assert mesh.body_count == 1
    assert len(mesh.faces) < 20_000
    assert np.all(mesh.area_faces > 0)
    # metres: every built-in fits in a 20 cm cube and is larger than 2 cm
    extent = mesh.extents
    assert extent.max() < 0.2 and extent.min() > 0.02


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_box_unions_exact(name: str) -> None:
    volume_mm3, bounds_mm = EXPECTED[name]
    mesh = load_builtin(name)
    assert mesh.volume * 1e9 == pytest.approx(volume_mm3, rel=1e-9)
    np.testing.assert_allclose(mesh.bounds * 1e3, bounds_mm, atol=1e-9)


def test_stairs_surface_area_has_no_internal_faces() -> None:
    # Boundary of the stairs union by hand (objects.md), faces per axis direction; a closed
    # surface has as much -axis as +axis face area.
    # +z: top plate 30*50 + bottom plate top not under the wall 40*30 = 2700
    # +x: top plate end 50*10 + wall face at x=10 above the bottom plate 30*20
    #     + bottom plate end 30*10 = 1400
    # +y (y=50): bottom plate 50*10 + wall 10*20 + top plate 30*10 = 1000
    expected_mm2 = 2 * (2700 + 1400 + 1000)
    assert load_builtin("stairs").area * 1e6 == pytest.approx(expected_mm2, rel=1e-9)


def test_two_posts_surface_area() -> None:
    # slab 100x80x20: 2*(100*80 + 100*20 + 80*20) = 23200; each post 20x20x30 adds its four
    # sides 4*20*30 = 2400 (its top replaces the slab area it covers).
    assert load_builtin("two-posts").area * 1e6 == pytest.approx(23_200 + 2 * 2_400, rel=1e-9)


def test_builtin_boxes_metres_and_none_for_curved() -> None:
    boxes = builtin_boxes("two-posts")
    assert boxes is not None and len(boxes) == 3
    lo, hi = boxes[1]
    np.testing.assert_allclose(lo, [0.0, 0.030, 0.020])
    np.testing.assert_allclose(hi, [0.020, 0.050, 0.050])
    assert builtin_boxes("mug") is None
    assert builtin_boxes("cylinder") is None
    assert len(builtin_boxes("stairs") or []) == 3


def test_mug_size_matches_ycb_mug() -> None:
    mesh = load_builtin("mug")
    np.testing.assert_allclose(np.sort(mesh.extents * 1e3), np.sort([87.8, 107.2, 104.8]), atol=0.5)
    # It is a cup: the centre of its opening is outside the material, the wall is material.
    assert not mesh.contains([[0.0, 0.0, 0.050]])[0]
    assert mesh.contains([[0.0419, 0.0, 0.050]])[0]  # inside the 4 mm wall on +x
    assert mesh.contains([[0.0, 0.0, 0.0025]])[0]  # inside the 5 mm bottom
    # the handle ring has a hole: a point between wall and handle is free, the genus is 1
    assert mesh.euler_number == 0
    assert not mesh.contains([[0.048, 0.0, 0.055]])[0]  # the hole, 43.9..52.3 mm
    # its outer bar (x 52.3..63.3 mm) is 14 mm wide in y, flat-sided
    assert mesh.contains([[0.0578, 0.0065, 0.055], [0.0578, -0.0065, 0.030]]).all()
    assert not mesh.contains([[0.0578, 0.0075, 0.055], [0.0578, -0.0075, 0.030]]).any()


def test_cylinder_volume() -> None:
    mesh = load_builtin("cylinder")
    # A 64-gon prism: area of the polygon * height.
    polygon = 0.5 * 64 * 20.0**2 * np.sin(2 * np.pi / 64)
    assert mesh.volume * 1e9 == pytest.approx(polygon * 60.0, rel=1e-9)


def test_fresh_copies() -> None:
    a = load_builtin("box")
    a.apply_translation([1.0, 0.0, 0.0])
    a.vertices[0] = [9.0, 9.0, 9.0]
    b = load_builtin("box")
    np.testing.assert_allclose(b.bounds, [[0, 0, 0], [0.06, 0.04, 0.03]])
    boxes = builtin_boxes("box")
    assert boxes is not None
    boxes[0][0][:] = 5.0
    again = builtin_boxes("box")
    assert again is not None
    np.testing.assert_allclose(again[0][0], 0.0)


def test_deterministic() -> None:
    a, b = load_builtin("mug"), load_builtin("mug")
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)


def test_unknown_name_lists_valid_names() -> None:
    assert is_builtin("stairs") and not is_builtin("Stairs") and not is_builtin("mug.stl")
    with pytest.raises(UnknownObjectError, match="two-posts") as info:
        load_builtin("teapot")
    assert "teapot" in str(info.value)
    with pytest.raises(UnknownObjectError):
        builtin_boxes("teapot")
    assert "36,000" in describe_builtin("stairs")
