"""Graph files: lossless round trip, clear errors, never unpickling."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np
import pytest

from planners.dmg.build import build_dmg
from planners.dmg.graph import DexterousManipulationGraph
from planners.dmg.graph_io import FORMAT_VERSION, load_graph, save_graph
from planners.dmg.params import DmgParams
from planners.errors import GraphFileError
from planners.mesh.objects import load_builtin


@pytest.fixture(scope="module")
def graph() -> DexterousManipulationGraph:
    return build_dmg(load_builtin("stairs"), DmgParams.from_edge_units(area_res_mm=15), "stairs")


def test_round_trip_is_lossless(graph: DexterousManipulationGraph, tmp_path: Path) -> None:
    path = save_graph(graph, tmp_path / "stairs.npz")
    loaded = load_graph(path)
    assert loaded.equals(graph)
    assert loaded.params == graph.params
    assert loaded.object_name == "stairs"
    assert set(loaded.timings_s) == set(graph.timings_s)
    # saving again gives the same arrays and leaves no temp file behind
    save_graph(loaded, tmp_path / "stairs.npz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["stairs.npz"]
    assert load_graph(tmp_path / "stairs.npz").equals(graph)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(GraphFileError, match="does not exist"):
        load_graph(tmp_path / "nope.npz")


def test_not_a_zip(tmp_path: Path) -> None:
    p = tmp_path / "g.npz"
    p.write_text("hello")
    with pytest.raises(GraphFileError, match=r"g\.npz.*not a \.npz.*dmg-gym build"):
        load_graph(p)


def test_truncated(graph: DexterousManipulationGraph, tmp_path: Path) -> None:
    p = save_graph(graph, tmp_path / "g.npz")
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(GraphFileError, match=r"g\.npz"):
        load_graph(p)


def test_corrupt_member(graph: DexterousManipulationGraph, tmp_path: Path) -> None:
    p = save_graph(graph, tmp_path / "g.npz")
    data = bytearray(p.read_bytes())
    mid = len(data) // 3
    data[mid : mid + 64] = b"\x00" * 64
    p.write_bytes(bytes(data))
    with pytest.raises(GraphFileError, match=r"g\.npz"):
        load_graph(p)


def test_foreign_npz(tmp_path: Path) -> None:
    p = tmp_path / "other.npz"
    np.savez(p, a=np.arange(3))
    with pytest.raises(GraphFileError, match="not a dmg-gym graph"):
        load_graph(p)


def test_wrong_version(graph: DexterousManipulationGraph, tmp_path: Path) -> None:
    p = save_graph(graph, tmp_path / "g.npz")
    with np.load(p) as d:
        arrays = {k: d[k] for k in d.files}
    arrays["version"] = np.array([FORMAT_VERSION + 1], dtype=np.int64)
    np.savez(p, **arrays)
    with pytest.raises(GraphFileError, match="version 2 is not supported"):
        load_graph(p)


def test_object_array_is_rejected_without_unpickling(
    graph: DexterousManipulationGraph, tmp_path: Path
) -> None:
    marker = tmp_path / "executed"

    class Evil:
        def __reduce__(self) -> tuple[object, tuple[str]]:
            return (open, (str(marker), "w"))

    p = save_graph(graph, tmp_path / "g.npz")
    with np.load(p) as d:
        arrays = {k: d[k] for k in d.files}
    evil = np.empty(1, dtype=object)
    evil[0] = Evil()
    arrays["node_area"] = evil
    buf = io.BytesIO()
    np.savez(buf, **arrays)  # savez pickles object arrays
    p.write_bytes(buf.getvalue())
    with zipfile.ZipFile(p) as z:
        assert "node_area.npy" in z.namelist()
    with pytest.raises(GraphFileError, match=r"g\.npz"):
        load_graph(p)
    assert not marker.exists()
