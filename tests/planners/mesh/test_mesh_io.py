"""Mesh loading: units, cleaning of messy scans, and a clear MeshError for each bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from planners.errors import InvalidParameterError, MeshError, UnknownObjectError
from planners.mesh.io import (
    MAX_FACES,
    MeshRepairWarning,
    declared_face_count,
    load_object,
    mesh_report,
)
from planners.mesh.objects import load_builtin


def _write_soup(path: Path, vertices: np.ndarray, faces: np.ndarray) -> Path:
    trimesh.Trimesh(vertices, faces, process=False).export(str(path))
    return path


def _messy_mug(tmp_path: Path, ext: str) -> tuple[Path, trimesh.Trimesh]:
    """The mug in mm as a triangle soup: 5% of faces dropped, 10% flipped, no shared vertices."""
    mug = load_builtin("mug")
    rng = np.random.default_rng(1234)
    kept = np.sort(rng.permutation(len(mug.faces))[: int(0.95 * len(mug.faces))])
    tri_mm = mug.vertices[mug.faces[kept]] * 1e3
    faces = np.arange(3 * len(kept)).reshape(-1, 3)
    flip = rng.random(len(kept)) < 0.10
    faces[flip] = faces[flip][:, ::-1]
    path = _write_soup(tmp_path / f"scan.{ext}", tri_mm.reshape(-1, 3), faces)
    return path, mug


def test_builtin_name_and_units_of_files(tmp_path: Path) -> None:
    mesh, name = load_object("two-posts")
    assert name == "two-posts" and mesh.volume * 1e9 == pytest.approx(184_000)
    box = load_builtin("box")
    for units, factor in (("m", 1.0), ("cm", 100.0), ("mm", 1000.0)):
        path = tmp_path / f"box_{units}.stl"
        scaled = box.copy()
        scaled.apply_scale(factor)
        scaled.export(str(path))
        loaded, lname = load_object(str(path), units=units)
        assert lname == f"box_{units}"
        np.testing.assert_allclose(loaded.bounds, box.bounds, atol=1e-9)
        assert loaded.is_watertight and loaded.volume == pytest.approx(box.volume)


@pytest.mark.parametrize("ext", ["stl", "ply", "obj", "off", "glb"])
def test_formats_roundtrip(tmp_path: Path, ext: str) -> None:
    mug = load_builtin("mug")
    path = tmp_path / f"mug.{ext}"
    mug.export(str(path))
    loaded, name = load_object(str(path))
    assert name == "mug"
    assert loaded.is_watertight
    assert loaded.volume == pytest.approx(mug.volume, rel=1e-6)
    assert len(loaded.faces) == len(mug.faces)


@pytest.mark.parametrize("ext", ["stl", "ply", "obj"])
def test_messy_scan_in_mm_is_cleaned_and_closed(tmp_path: Path, ext: str) -> None:
    path, mug = _messy_mug(tmp_path, ext)
    with pytest.warns(MeshRepairWarning) as record:
        mesh, name = load_object(str(path), units="mm")
    messages = [str(r.message) for r in record]
    assert len(messages) == 1 and "is open (not watertight): closed" in messages[0]
    assert name == "scan"
    np.testing.assert_allclose(mesh.bounds, mug.bounds, atol=1e-6)
    assert mesh.is_watertight and mesh.is_winding_consistent  # the holes are closed
    assert mesh.volume == pytest.approx(mug.volume, rel=0.02)
    kept = int(0.95 * len(mug.faces))
    assert len(mesh.faces) > kept  # the scan's faces first, then the fills
    # the soup's duplicates were merged: only the fans' centres are new vertices
    assert len(mug.vertices) <= len(mesh.vertices) < len(mug.vertices) + len(mesh.faces) - kept
    # every face of the scan points the way the original (outward) face at the same place does
    tree = cKDTree(mug.triangles_center)
    _, idx = tree.query(mesh.triangles_center[:kept])
    dots = np.einsum("ij,ij->i", mesh.face_normals[:kept], mug.face_normals[idx])
    assert np.all(dots > 0.99)


def _open_box_mm() -> trimesh.Trimesh:
    """The built-in box in mm without its top face (two triangles): a 60 x 40 mm hole."""
    box = load_builtin("box")
    box.apply_scale(1000.0)
    top = box.face_normals[:, 2] > 0.9
    return trimesh.Trimesh(box.vertices, box.faces[~top], process=False)


def test_open_box_is_closed_exactly_with_a_warning(tmp_path: Path) -> None:
    path = tmp_path / "open_box.stl"
    _open_box_mm().export(str(path))
    with pytest.warns(MeshRepairWarning, match=r"closed 1 hole\(s\) \(4 boundary edges") as rec:
        mesh, _ = load_object(str(path), units="mm")
    assert "60 mm across" in str(rec[0].message) and "4 new faces" in str(rec[0].message)
    box = load_builtin("box")
    assert mesh.is_watertight and mesh.volume == pytest.approx(box.volume, rel=1e-9)
    np.testing.assert_allclose(mesh.bounds, box.bounds, atol=1e-9)
    # the fill lies in the missing face's plane, facing out
    new = mesh.triangles_center[:, 2] > box.bounds[1, 2] - 1e-9
    assert new.sum() == 4 and np.all(mesh.face_normals[new, 2] > 0.999)


def test_open_bodies_are_each_closed() -> None:
    a = _open_box_mm()
    b = a.copy()
    b.apply_translation([100.0, 0.0, 0.0])
    with pytest.warns(MeshRepairWarning) as record:
        mesh, _ = load_object(trimesh.util.concatenate([a, b]), units="mm")
    messages = " ".join(str(r.message) for r in record)
    assert "2 separate bodies" in messages and "closed 2 hole(s)" in messages
    assert mesh.is_watertight and mesh.volume == pytest.approx(2 * load_builtin("box").volume)


@pytest.mark.filterwarnings("ignore::planners.mesh.io.MeshRepairWarning")  # the fin: a body
def test_open_non_manifold_mesh_is_refused() -> None:
    a = _open_box_mm()
    edge = np.flatnonzero((a.vertices[:, 1] == 0) & (a.vertices[:, 2] == 0))  # x from 0 to 60
    assert len(edge) == 2
    fin = trimesh.Trimesh(  # a third face on that edge of the bottom
        np.vstack([a.vertices, [[30.0, -20.0, -20.0]]]),
        np.vstack([a.faces, [[edge[0], edge[1], len(a.vertices)]]]),
        process=False,
    )
    with pytest.raises(MeshError, match="non-manifold"):
        load_object(fin, units="mm")


def test_trimesh_object_in_units_and_its_name() -> None:
    box = load_builtin("box")
    mm = trimesh.Trimesh(box.vertices * 1000.0, box.faces)  # no metadata
    before = mm.vertices.copy()
    mesh, name = load_object(mm, units="mm")
    np.testing.assert_allclose(mesh.bounds, box.bounds, atol=1e-12)
    assert np.array_equal(mm.vertices, before)  # the caller's mesh is not modified
    assert name.startswith("mesh-") and len(name) == 13
    assert load_object(mm, units="mm")[1] == name  # the name is the content's
    mm.metadata["name"] = "my-box"
    assert load_object(mm, units="mm")[1] == "my-box"
    with pytest.raises(MeshError, match="did you mean --units mm"):
        load_object(mm)  # 72 m across in metres
    with pytest.raises(UnknownObjectError, match=r"trimesh\.Trimesh"):
        load_object(42)  # type: ignore[arg-type]


def test_duplicate_and_degenerate_faces_removed(tmp_path: Path) -> None:
    box = load_builtin("box")
    v = np.vstack([box.vertices, box.vertices[:1]])  # one extra duplicate vertex
    extra = np.array([[0, 1, 8], [0, 0, 1]])  # degenerate (uses the duplicate) and repeated
    faces = np.vstack([box.faces, box.faces[:2], extra])
    mesh, _ = load_object(str(_write_soup(tmp_path / "dups.ply", v, faces)))
    assert len(mesh.faces) == 12 and len(mesh.vertices) == 8 and mesh.is_watertight


def test_inverted_box_is_turned_outward(tmp_path: Path) -> None:
    box = load_builtin("box")
    path = _write_soup(tmp_path / "inside_out.stl", box.vertices, box.faces[:, ::-1])
    mesh, _ = load_object(str(path))
    assert mesh.volume == pytest.approx(box.volume)


def test_separate_bodies_and_debris(tmp_path: Path) -> None:
    a = load_builtin("box")
    b = load_builtin("cylinder")
    b.apply_translation([0.1, 0.0, 0.0])
    crumb = trimesh.creation.box(extents=[0.001, 0.001, 0.001])
    crumb.apply_translation([0.0, 0.1, 0.0])
    both = trimesh.util.concatenate([a, b, crumb])
    path = tmp_path / "parts.stl"
    both.export(str(path))
    with pytest.warns(MeshRepairWarning) as record:
        mesh, _ = load_object(str(path))
    messages = " ".join(str(r.message) for r in record)
    assert "dropped 1 small" in messages and "2 separate bodies" in messages
    assert len(mesh.faces) == len(a.faces) + len(b.faces)
    assert mesh_report(mesh)["bodies"] == 2


# ------------------------------------------------------------------ bad inputs
def test_missing_file_and_unknown_name(tmp_path: Path) -> None:
    with pytest.raises(MeshError, match="does not exist"):
        load_object(str(tmp_path / "nope.stl"))
    with pytest.raises(UnknownObjectError, match="stairs"):
        load_object("teapot")
    with pytest.raises(InvalidParameterError, match="units"):
        load_object("box", units="inch")


def test_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "empty.stl"
    path.write_bytes(b"")
    with pytest.raises(MeshError, match="empty"):
        load_object(str(path))


def test_mesh_without_faces(tmp_path: Path) -> None:
    path = tmp_path / "points.ply"
    trimesh.PointCloud(np.random.default_rng(0).random((20, 3)) * 0.05).export(str(path))
    with pytest.raises(MeshError, match="no triangle"):
        load_object(str(path))


def test_not_a_mesh(tmp_path: Path) -> None:
    for name, content in (
        ("notes.stl", b"hello, I am not a mesh\n" * 3),
        ("x.obj", b"\x00\xff" * 99),
    ):
        path = tmp_path / name
        path.write_bytes(content)
        with pytest.raises(MeshError, match=r"cannot read|no triangle"):
            load_object(str(path))
    path = tmp_path / "graph.npz"
    np.savez(path, a=np.zeros(3))
    with pytest.raises(MeshError, match="graph file"):
        load_object(str(path))
    with pytest.raises(MeshError, match="not a file"):
        load_object(str(tmp_path) + "/")


def test_nan_vertices(tmp_path: Path) -> None:
    box = load_builtin("box")
    v = box.vertices.copy()
    v[3] = [np.nan, 0.0, 0.0]
    path = tmp_path / "nan.obj"
    path.write_text(
        "".join(f"v {x} {y} {z}\n" for x, y, z in v)
        + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in box.faces)
    )
    with pytest.raises(MeshError, match="NaN"):
        load_object(str(path))


def test_only_zero_area_faces(tmp_path: Path) -> None:
    v = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.02, 0.0, 0.0], [0.03, 0.0, 0.0]])
    path = _write_soup(tmp_path / "flat.ply", v, np.array([[0, 1, 2], [1, 2, 3]]))
    with pytest.raises(MeshError, match="zero-area"):
        load_object(str(path))


def test_too_large_and_too_small(tmp_path: Path) -> None:
    box = load_builtin("box")
    huge = box.copy()
    huge.apply_scale(2000.0 / 0.06)  # 2 km long in metres
    path = tmp_path / "km.stl"
    huge.export(str(path))
    with pytest.raises(MeshError, match=r"did you mean --units mm\?"):
        load_object(str(path))
    mm_file = tmp_path / "box_mm.stl"
    scaled = box.copy()
    scaled.apply_scale(1000.0)
    scaled.export(str(mm_file))
    with pytest.raises(MeshError, match="--units mm"):
        load_object(str(mm_file))  # forgot --units mm: 60 m long
    assert load_object(str(mm_file), units="mm")[0].extents.max() == pytest.approx(0.06)
    tiny = box.copy()
    tiny.apply_scale(0.05)  # 3 mm
    tiny_path = tmp_path / "tiny.stl"
    tiny.export(str(tiny_path))
    with pytest.raises(MeshError, match="under the 5 mm minimum"):
        load_object(str(tiny_path))
    with pytest.raises(MeshError, match=r"did you mean --units m\?"):
        load_object(str(_write_soup(tmp_path / "m_as_mm.stl", box.vertices, box.faces)), "mm")


def _torus_stl(path: Path, n: int) -> int:
    """Binary STL of an n x n torus grid (2 n^2 faces), written with numpy."""
    u = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    uu, vv = np.meshgrid(u, u, indexing="ij")
    major, minor = 0.04, 0.015
    points = np.stack(
        [
            (major + minor * np.cos(vv)) * np.cos(uu),
            (major + minor * np.cos(vv)) * np.sin(uu),
            minor * np.sin(vv),
        ],
        axis=-1,
    ).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * n + j).ravel()
    b = (((i + 1) % n) * n + j).ravel()
    c = (((i + 1) % n) * n + (j + 1) % n).ravel()
    d = (i * n + (j + 1) % n).ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    record = np.dtype([("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)), ("attr", "<u2")])
    data = np.zeros(len(faces), dtype=record)
    data["corners"] = points[faces]
    with path.open("wb") as handle:
        handle.write(b"\0" * 80)
        handle.write(np.uint32(len(faces)).tobytes())
        data.tofile(handle)
    return len(faces)


def test_huge_binary_stl_header_is_read_cheaply(tmp_path: Path) -> None:
    path = tmp_path / "t.stl"
    n_faces = _torus_stl(path, 40)
    assert declared_face_count(path) == n_faces
    with path.open("r+b") as handle:  # claim 50 M faces: refused before reading
        handle.seek(80)
        handle.write(np.uint32(50_000_000).tobytes())
    assert declared_face_count(path) is None  # size does not match the header: not trusted
    with path.open("wb") as handle:  # a sparse file of 15 M faces (750 MB, instant)
        handle.write(b"\0" * 80 + np.uint32(15_000_000).tobytes())
        handle.truncate(84 + 50 * 15_000_000)
    with pytest.raises(MeshError, match="15,000,000 faces, over the"):
        load_object(str(path))
    with path.open("r+b") as handle:  # 40 M faces: refused on the file size alone
        handle.seek(80)
        handle.write(np.uint32(40_000_000).tobytes())
        handle.truncate(84 + 50 * 40_000_000)
    with pytest.raises(MeshError, match="GB limit"):
        load_object(str(path))


# The peak is this process's own high-water mark (VmHWM). ru_maxrss is not: Linux carries the
# parent's peak across fork/exec into it, so under a grown pytest worker it reads that instead.
_BIG_SCRIPT = """
import re, resource, sys, warnings
from pathlib import Path
from planners.mesh.io import load_object
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    mesh, _ = load_object(sys.argv[1])
status = Path("/proc/self/status")
if status.exists():
    peak_mb = int(re.search(r"VmHWM:\\s+(\\d+) kB", status.read_text()).group(1)) // 1024
else:
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024
print(len(mesh.faces), peak_mb)
print(" | ".join(str(w.message) for w in caught))
"""


def test_five_million_faces_are_simplified_in_bounded_memory(tmp_path: Path) -> None:
    path = tmp_path / "big.stl"
    n_faces = _torus_stl(path, 1582)
    assert n_faces > 5_000_000
    out = subprocess.run(
        [sys.executable, "-c", _BIG_SCRIPT, str(path)],
        capture_output=True,
        text=True,
        check=True,
        cwd=Path(__file__).resolve().parents[3],
    )
    path.unlink()  # 250 MB
    first, messages = out.stdout.splitlines()[:2]
    faces, peak_mb = (int(x) for x in first.split())
    assert 50_000 < faces <= MAX_FACES
    assert peak_mb < 3_000  # the 250 MB file must not need many GB
    assert "simplified" in messages and "5,005,448" in messages


def test_messy_scan_gives_a_sensible_graph(tmp_path: Path) -> None:
    from planners.dmg.build import build_dmg
    from planners.dmg.params import DmgParams

    params = DmgParams.from_edge_units(area_res_mm=15.0)
    path, mug = _messy_mug(tmp_path, "stl")
    with pytest.warns(MeshRepairWarning, match="closed"):
        mesh, name = load_object(str(path), units="mm")
    graph = build_dmg(mesh, params, name=name)
    clean = build_dmg(mug, params, name="mug")
    assert graph.n_nodes > 100
    assert graph.n_components >= 3
    assert graph.n_edges > graph.n_nodes // 4
    # the holes and flipped faces change the graph only a little
    assert abs(graph.n_nodes - clean.n_nodes) <= 0.2 * clean.n_nodes
    assert abs(graph.n_components - clean.n_components) <= 0.3 * clean.n_components
