"""``dmg-gym plan``: JSON fields, infeasible queries, malformed input, graph/mesh mismatch."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from dmg_gym.cli import main
from planners.planning.plan_types import Plan


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_box_in_hand_json_one_translation(capsys, tmp_path: Path) -> None:
    png = tmp_path / "plan.png"
    code, out, err = run(
        capsys,
        "plan",
        "box",
        "--units",
        "mm",
        "--start",
        "10",
        "5",
        "30",
        "90",
        "--goal",
        "50",
        "5",
        "30",
        "90",
        "--json",
        "-o",
        str(png),
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["kind"] == "in-hand"
    assert [p["type"] for p in d["primitives"]] == ["translation"]
    assert np.allclose(d["primitives"][0]["vector_m"], [0.04, 0, 0], atol=1e-9)
    assert np.allclose(d["path"][0]["contact_m"], [0.01, 0.005, 0.03])
    assert np.allclose(d["path"][-1]["contact_m"], [0.05, 0.005, 0.03])
    assert d["path"][0]["angle_deg"] == pytest.approx(90.0)
    assert isinstance(d["planning_time_s"], float)
    assert Plan.from_dict(d).to_dict() == d
    assert png.stat().st_size > 10_000


def test_two_posts_regrasp_json(capsys) -> None:
    code, out, err = run(
        capsys,
        "plan",
        "two-posts",
        "--units",
        "mm",
        "--start",
        "85",
        "10",
        "0",
        "90",
        "--goal",
        "35",
        "40",
        "20",
        "300",
        "--json",
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["kind"] == "regrasp"
    assert set(d["sequences"]) == {"S0", "S2", "S1"}
    assert set(d["grasps"]) == {"release_first", "grasp_second", "release_second", "grasp_first"}
    for g in d["grasps"].values():
        assert set(g) >= {"contact_m", "secondary_contact_m", "angle_deg"}


def test_angle_not_free_is_infeasible(capsys) -> None:
    # On two-posts' slab top in the gap, 0 deg points into a post.
    code, out, _ = run(
        capsys,
        "plan",
        "two-posts",
        "--units",
        "mm",
        "--start",
        "35",
        "40",
        "20",
        "0",
        "--goal",
        "85",
        "10",
        "20",
        "90",
        "--json",
    )
    assert code == 0
    d = json.loads(out)
    assert d["kind"] == "infeasible" and "not free" in d["reason"]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--start", "30", "20", "80", "0", "--goal", "10", "5", "30", "0"], "from the"),
        (["--start", "30", "20", "30", "720", "--goal", "10", "5", "30", "0"], "out of range"),
        (["--start", "30", "20", "30", "0"], "goal"),
        (["--start-node", "0", "--goal", "10", "5", "30", "0"], "angle"),
        (["--start", "30", "20", "30", "nan", "--goal", "10", "5", "30", "0"], "finite"),
    ],
)
def test_malformed_queries_exit_2(capsys, argv, needle) -> None:
    code, _, err = run(capsys, "plan", "box", "--units", "mm", *argv)
    assert code == 2
    assert err.startswith("error:") and needle in err


def test_graph_file_from_another_object(capsys, tmp_path: Path) -> None:
    from planners.dmg import graph_io
    from planners.dmg.build import build_dmg
    from planners.dmg.params import DmgParams
    from planners.mesh.objects import load_builtin

    graph = build_dmg(load_builtin("box"), DmgParams(), "box")
    path = tmp_path / "box.npz"
    graph_io.save_graph(graph, path)
    code, out, err = run(
        capsys,
        "plan",
        str(path),
        "--units",
        "mm",
        "--start",
        "10",
        "5",
        "30",
        "90",
        "--goal",
        "50",
        "5",
        "30",
        "90",
        "--json",
    )
    assert code == 0, err
    assert json.loads(out)["kind"] == "in-hand"
    import trimesh

    other = tmp_path / "cyl.stl"
    trimesh.creation.cylinder(radius=0.02, height=0.05).export(other)
    code, _, err = run(
        capsys,
        "plan",
        str(path),
        "--mesh",
        str(other),
        "--start",
        "0.01",
        "0.005",
        "0.03",
        "90",
        "--goal",
        "0.05",
        "0.005",
        "0.03",
        "90",
    )
    assert code == 2 and "graph file is from another object" in err
