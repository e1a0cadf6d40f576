"""Dense deterministic surface sampling: on the surface, uniform, covering, bounded."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from planners.dmg.sampling import MAX_SAMPLES, sample_surface
from planners.errors import MeshError
from planners.mesh.objects import load_builtin


def _box() -> trimesh.Trimesh:
    return trimesh.creation.box(bounds=[[0, 0, 0], [0.06, 0.04, 0.03]])


def test_deterministic() -> None:
    a = sample_surface(load_builtin("mug"), 0.002)
    b = sample_surface(load_builtin("mug"), 0.002)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.normals, b.normals)


@pytest.mark.parametrize("name", ["box", "stairs", "two-posts", "mug", "cylinder"])
def test_on_surface_and_area(name: str) -> None:
    mesh = load_builtin(name)
    s = sample_surface(mesh, 0.002)
    assert s.weights.sum() == pytest.approx(mesh.area, rel=1e-9)
    _, dist, _ = trimesh.proximity.closest_point(mesh, s.points[::11])
    assert dist.max() < 1e-9
    np.testing.assert_allclose(np.linalg.norm(s.normals, axis=1), 1.0)
    # each sample carries its own face's outward normal
    np.testing.assert_allclose(s.normals, mesh.face_normals[s.triangle], atol=1e-12)
    # about one sample per h^2
    # about one sample per h^2 (cylinder caps are fans of slivers: up to ~1.6x)
    assert 0.7 < s.n_samples * 0.002**2 / mesh.area < 1.7


def test_box_normals_point_outward() -> None:
    s = sample_surface(_box(), 0.002)
    centre = np.array([0.03, 0.02, 0.015])
    assert ((s.points - centre) * s.normals).sum(axis=1).min() > 0


@pytest.mark.parametrize("name", ["box", "two-posts", "mug"])
def test_covering_radius_holds(name: str) -> None:
    mesh = load_builtin(name)
    s = sample_surface(mesh, 0.0025)
    dense = sample_surface(mesh, 0.0004).points
    d, _ = cKDTree(s.points).query(dense)
    assert d.max() <= s.covering_radius_m + 1e-12
    assert s.covering_radius_m < 3.0 * 0.0025


def test_refine_children_stay_in_sub_triangle() -> None:
    s = sample_surface(_box(), 0.005)
    kids = s.refine(3).reshape(s.n_samples, 9, 3)
    assert np.linalg.norm(kids - s.points[:, None, :], axis=2).max() <= s.cover.max() + 1e-15
    # children are the centroids of the sub-triangle's 9 similar parts: mean = parent
    np.testing.assert_allclose(kids.mean(axis=1), s.points, atol=1e-15)
    _, dist, _ = trimesh.proximity.closest_point(_box(), kids.reshape(-1, 3)[::5])
    assert dist.max() < 1e-12


def test_slivers_are_not_oversampled() -> None:
    # a 100 x 1 mm strip of two slivers
    v = np.array([[0, 0, 0], [0.1, 0, 0], [0.1, 0.001, 0], [0, 0.001, 0]], dtype=float)
    mesh = trimesh.Trimesh(v, [[0, 1, 2], [0, 2, 3]], process=False)
    s = sample_surface(mesh, 0.001)
    assert 50 <= s.n_samples <= 200
    assert s.weights.sum() == pytest.approx(1e-4)


def test_errors() -> None:
    with pytest.raises(MeshError, match="millimetres"):
        sample_surface(trimesh.creation.box(extents=[60, 40, 30]), 0.002)
    with pytest.raises(MeshError, match="limit"):
        sample_surface(trimesh.creation.box(extents=[1.0, 1.0, 1.0]), 0.0002)
    assert MAX_SAMPLES >= 2_000_000
    with pytest.raises(MeshError, match="NaN"):
        sample_surface(
            trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]], [[0, 1, 2]], process=False), 0.1
        )
    with pytest.raises(MeshError):
        sample_surface("box", 0.1)  # type: ignore[arg-type]
