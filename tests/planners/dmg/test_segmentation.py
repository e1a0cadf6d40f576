"""Supervoxel-style areas: size, no area across a thin wall, sound adjacency."""

from __future__ import annotations

import numpy as np
import pytest

from planners.dmg.sampling import default_spacing_m, sample_surface
from planners.dmg.segmentation import ADJACENCY_MIN_NORMAL_DOT, segment_surface
from planners.mesh.objects import load_builtin


@pytest.mark.parametrize("name", ["box", "stairs", "two-posts", "mug"])
@pytest.mark.parametrize("res_mm", [10, 15, 20])
def test_mean_area_diameter_within_30_percent(name: str, res_mm: int) -> None:
    r = res_mm * 1e-3
    seg = segment_surface(sample_surface(load_builtin(name), default_spacing_m(r)), r)
    assert 0.7 * r <= seg.diameters.mean() <= 1.3 * r


def test_box_face_areas_count() -> None:
    # 60 x 40 x 30 mm at 10 mm: 24 + 24 + 18 + 18 + 12 + 12 cells of the faces
    r = 0.010
    seg = segment_surface(sample_surface(load_builtin("box"), default_spacing_m(r)), r)
    assert seg.n_areas == 108


def test_thin_mug_wall_never_shares_an_area() -> None:
    r = 0.020
    s = sample_surface(load_builtin("mug"), default_spacing_m(r))
    seg = segment_surface(s, r)
    # every sample's normal agrees with its area's (no area spans both sides of the wall)
    dots = (s.normals * seg.normals[seg.labels]).sum(axis=1)
    assert dots.min() > 0.0
    # no adjacency between areas facing opposite ways (inner/outer wall)
    i, j = seg.edges.T
    assert ((seg.normals[i] * seg.normals[j]).sum(axis=1) > ADJACENCY_MIN_NORMAL_DOT - 0.3).all()


def test_contacts_are_own_samples_and_structure() -> None:
    r = 0.015
    s = sample_surface(load_builtin("two-posts"), default_spacing_m(r))
    seg = segment_surface(s, r)
    a = seg.n_areas
    assert np.array_equal(np.bincount(seg.labels, minlength=a), np.diff(seg.ptr))
    assert (seg.labels[seg.order[seg.ptr[:-1]]] == np.arange(a)).all()
    np.testing.assert_array_equal(seg.contacts, s.points[seg.order[seg.ptr[:-1]]])
    # the contact is the area's sample nearest its centroid
    d = np.linalg.norm(s.points - seg.centroids[seg.labels], axis=1)
    best = np.full(a, np.inf)
    np.minimum.at(best, seg.labels, d)
    np.testing.assert_allclose(np.linalg.norm(seg.contacts - seg.centroids, axis=1), best)
    np.testing.assert_allclose(np.linalg.norm(seg.normals, axis=1), 1.0)
    e = seg.edges
    assert (e[:, 0] < e[:, 1]).all() and len(np.unique(e, axis=0)) == len(e)
    # the surface is connected: one component of the area adjacency
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    adj = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(a, a))
    assert connected_components(adj, directed=False)[0] == 1


def test_deterministic() -> None:
    s = sample_surface(load_builtin("stairs"), default_spacing_m(0.01))
    a, b = segment_surface(s, 0.01), segment_surface(s, 0.01)
    assert np.array_equal(a.labels, b.labels) and np.array_equal(a.edges, b.edges)


@pytest.mark.parametrize("name", ["stairs", "mug"])
def test_adjacency_matches_brute_force_pairs(name: str) -> None:
    # independent answer: every sample pair within 1.5 h (KD tree), different areas,
    # normals less than 120 deg apart
    from scipy.spatial import cKDTree

    from planners.dmg.segmentation import ADJACENCY_RADIUS_H

    r = 0.015
    s = sample_surface(load_builtin(name), default_spacing_m(r))
    seg = segment_surface(s, r)
    pairs = cKDTree(s.points).query_pairs(ADJACENCY_RADIUS_H * s.spacing_m, output_type="ndarray")
    la, lb = seg.labels[pairs[:, 0]], seg.labels[pairs[:, 1]]
    dots = (s.normals[pairs[:, 0]] * s.normals[pairs[:, 1]]).sum(axis=1)
    ok = (la != lb) & (dots > ADJACENCY_MIN_NORMAL_DOT)
    expected = np.unique(np.stack([np.minimum(la, lb), np.maximum(la, lb)], 1)[ok], axis=0)
    assert len(expected) > seg.n_areas
    np.testing.assert_array_equal(seg.edges, expected)
