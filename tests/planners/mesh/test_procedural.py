"""The project's own object set: valid meshes, deterministic draws, loadable, a DMG on them."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import trimesh

from planners.dmg.build import build_dmg, mesh_digest
from planners.dmg.params import DmgParams
from planners.errors import UnknownObjectError
from planners.mesh.holdable import hold_check
from planners.mesh.io import load_object
from planners.mesh.objects import BUILTIN_OBJECTS
from planners.mesh.procedural import (
    FAMILIES,
    OWN_PREFIX,
    generate,
    object_rng,
    own_object,
    own_objects,
)
from planners.planning.antipodal import RegraspParams, antipodal_pairs
from planners.planning.context import PlannerContext

NAMES = own_objects()


def test_at_least_30_named_objects_in_every_family() -> None:
    assert len(NAMES) >= 30 and len(set(NAMES)) == len(NAMES)
    assert not set(NAMES) & set(BUILTIN_OBJECTS)
    for family in FAMILIES:
        assert sum(name.rpartition("-")[0] == family for name in NAMES) >= 3
    # the families the object suite needs (holes, notches, extrusions)
    assert {"holed-box", "notched-box", "l-extrusion", "t-extrusion", "u-extrusion"} <= set(
        FAMILIES
    )
    assert {"cylinder", "capsule", "ring", "cup", "convex", "box-union"} <= set(FAMILIES)


@pytest.mark.parametrize("name", NAMES)
def test_each_is_one_watertight_body_40_to_150_mm_and_holdable(name: str) -> None:
    mesh = own_object(name)
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    assert len(mesh.split(only_watertight=False)) == 1
    assert 0.040 <= float(mesh.extents.max()) <= 0.150
    assert hold_check(mesh).holdable  # the rule gym.make refuses objects by
    lo, hi = mesh.bounds  # bounding box centred on z, base at z = 0
    np.testing.assert_allclose([lo[0] + hi[0], lo[1] + hi[1], lo[2]], 0.0, atol=1e-12)


def test_families_have_their_shape() -> None:
    # independent facts of each family: holes and rings have a hole through them (genus 1:
    # Euler number 0), extrusions and notched boxes do not; a cup holds water (its volume
    # is well under its bounding cylinder's); a convex polyhedron is convex
    for i in (1, 2, 3):
        assert own_object(f"ring-{i}").euler_number == 0
        assert own_object(f"holed-box-{i}").euler_number <= 0
        assert own_object(f"l-extrusion-{i}").euler_number == 2
        assert own_object(f"notched-box-{i}").euler_number == 2
        assert own_object(f"convex-{i}").is_convex
        capsule = own_object(f"capsule-{i}")
        x, y, z = capsule.extents
        assert x == pytest.approx(y, rel=1e-3) and z > x
    for i in (1, 2):  # the narrow cups
        cup = own_object(f"cup-{i}")
        radius, height = cup.extents[0] / 2, cup.extents[2]
        assert cup.volume < 0.6 * np.pi * radius**2 * height
    assert own_object("cup-3").euler_number == 0  # the handle's loop


def test_same_seed_same_mesh_other_seed_other_mesh() -> None:
    for name in ("convex-2", "box-union-1", "notched-box-3", "cup-3"):
        a = generate(name, object_rng(name, 7))
        b = generate(name, object_rng(name, 7))
        assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
        c = generate(name, np.random.default_rng([8, NAMES.index(name)]))
        assert mesh_digest(a) != mesh_digest(c)
    # the cached copy is the default seed's draw, and a fresh copy each time
    first = own_object("t-extrusion-2")
    first.apply_translation([1.0, 0.0, 0.0])
    again = own_object(OWN_PREFIX + "t-extrusion-2")
    assert mesh_digest(again) == mesh_digest(generate("t-extrusion-2", object_rng("t-extrusion-2")))


def test_same_mesh_in_another_process() -> None:
    code = (
        "from planners.dmg.build import mesh_digest; "
        "from planners.mesh.procedural import own_object; "
        "print(mesh_digest(own_object('box-union-3')))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == mesh_digest(own_object("box-union-3"))


def test_loadable_as_own_name_everywhere_an_object_name_is() -> None:
    mesh, name = load_object("own:l-extrusion-1", units="mm")  # units do not apply
    assert name == "own:l-extrusion-1"
    assert mesh_digest(mesh) == mesh_digest(own_object("l-extrusion-1"))
    with pytest.raises(UnknownObjectError, match="own:holed-box-1"):
        load_object("own:teapot")
    with pytest.raises(UnknownObjectError, match="own:"):
        load_object("teapot")


@pytest.mark.parametrize("name", ["l-extrusion-1", "ring-1", "cup-3", "convex-3"])
def test_a_dmg_builds_with_grasps_the_gripper_closes_on(name: str) -> None:
    mesh = own_object(name)
    graph = build_dmg(mesh, DmgParams(), name=OWN_PREFIX + name)
    assert graph.n_nodes > 50 and graph.n_edges > 0 and graph.n_components >= 2
    ctx = PlannerContext(graph, mesh)
    anti = antipodal_pairs(ctx, RegraspParams(max_opening_m=0.045))
    assert anti.any()
    # every node's contact lies on the surface
    _, dist, _ = trimesh.proximity.closest_point(mesh, graph.node_contacts_in_object)
    assert float(dist.max()) < 1e-3
