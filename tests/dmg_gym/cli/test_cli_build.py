"""``dmg-gym build / show / demo``: JSON report, pictures, and one ``error:`` line on bad input."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dmg_gym.cli import main
from planners.mesh.objects import load_builtin

CONSOLE_SCRIPT = Path(sys.executable).parent / "dmg-gym"


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse usage errors
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def _assert_one_error_line(code: int, err: str, *needles: str) -> None:
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error:"), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], lines[0]


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["build", "teapot"], "teapot"),
        (["build", "box", "--area-res-mm", "-3"], "--area-res-mm"),
        (["build", "box", "--area-res-mm", "0"], "--area-res-mm"),
        (["build", "box", "--angle-res-deg", "nan"], "--angle-res-deg"),
        (["build", "box", "--angle-res-deg", "7"], "divide 360"),
        (["build", "box", "--finger-length-mm", "-40"], "--finger-length-mm"),
        (["build", "box", "--normal-threshold", "3"], "normal threshold"),
        (["build", "box", "--area-res-mm", "ten"], "invalid float"),
        (["build", "box", "--units", "inch"], "invalid choice"),
        (["build", "box", "-o", "graph.txt"], ".npz"),
        (["build", "box", "-o", "/nonexistent-dir/g.npz"], "does not exist"),
        (["build", "box", "--include-nodes"], "--json"),
        (["build"], "OBJECT"),
        (["show", "teapot", "-o", "x.png"], "teapot"),
        (["show", "/nonexistent/graph.npz", "-o", "x.png"], "does not exist"),
        (["show", "box", "-o", "x.jpg"], ".png"),
        (["demo", "--object", "teapot"], "invalid choice"),
    ],
)
def test_bad_input_gives_one_error_line(
    argv: list[str], needle: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = _run(argv, capsys)
    _assert_one_error_line(code, err, needle)
    assert out == ""


def test_bad_mesh_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "missing.stl"
    code, _, err = _run(["build", str(missing)], capsys)
    _assert_one_error_line(code, err, "does not exist")
    garbage = tmp_path / "garbage.stl"
    garbage.write_text("this is not a mesh\n")
    code, _, err = _run(["build", str(garbage)], capsys)
    _assert_one_error_line(code, err, "garbage.stl")
    big = tmp_path / "box_mm.stl"
    mesh = load_builtin("box")
    mesh.apply_scale(1000.0)
    mesh.export(str(big))
    code, _, err = _run(["build", str(big)], capsys)  # forgot --units mm
    _assert_one_error_line(code, err, "--units mm")


def test_corrupt_graph_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(b"PK\x03\x04 definitely not a zip archive")
    code, _, err = _run(["show", str(corrupt), "-o", str(tmp_path / "x.png")], capsys)
    _assert_one_error_line(code, err)
    other = tmp_path / "other.npz"
    np.savez(other, something=np.zeros(3))
    code, _, err = _run(["show", str(other), "-o", str(tmp_path / "x.png")], capsys)
    _assert_one_error_line(code, err)
    assert not (tmp_path / "x.png").exists()


# ------------------------------------------------------------------ building
def test_build_json_report(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(["build", "box", "--json", "--area-res-mm", "15"], capsys)
    assert code == 0, err
    report = json.loads(out)
    assert report["object"] == "box"
    for key in ("nodes", "edges", "components", "areas"):
        assert isinstance(report[key], int) and report[key] >= 0
    assert report["nodes"] > 0 and report["areas"] > 0
    assert set(report["timings_s"]) >= {"sampling", "segmentation", "refinement", "total"}
    assert report["timings_s"]["total"] >= report["timings_s"]["refinement"] >= 0
    assert report["params"]["area_res_mm"] == pytest.approx(15.0)
    assert report["params"]["angle_res_deg"] == pytest.approx(5.0)
    assert 3.0 < report["mean_area_diameter_mm"] < 40.0
    assert report["mesh"]["watertight"] is True
    assert "node_list" not in report
    # objects.md: a plain box gives 6 components at delta_n = 0.15 (one per face)
    assert report["components"] == 6


def test_build_include_nodes(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(
        ["build", "box", "--json", "--include-nodes", "--area-res-mm", "15"], capsys
    )
    assert code == 0, err
    report = json.loads(out)
    nodes = report["node_list"]
    assert len(nodes) == report["nodes"]
    assert [n["id"] for n in nodes] == list(range(len(nodes)))
    components = set()
    for node in nodes:
        x, y, z = node["contact_m"]
        assert -1e-6 <= x <= 0.060 + 1e-6 and -1e-6 <= y <= 0.040 + 1e-6
        assert -1e-6 <= z <= 0.030 + 1e-6  # metres, on the 60 x 40 x 30 mm box
        assert math.isclose(float(np.linalg.norm(node["normal"])), 1.0, rel_tol=1e-6)
        assert 0 <= node["component"] < report["components"]
        components.add(node["component"])
        assert node["angles_deg"], "a node has at least one free angle interval"
        for lo, hi in node["angles_deg"]:
            assert 0.0 <= lo < 360.0 and 0.0 <= hi < 360.0
    assert components == set(range(report["components"]))


def test_build_human_summary_and_graph_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    graph_path = tmp_path / "stairs.npz"
    code, out, err = _run(["build", "stairs", "-o", str(graph_path)], capsys)
    assert code == 0, err
    assert out.startswith("stairs: ") and "nodes" in out and str(graph_path) in out
    assert graph_path.stat().st_size > 0
    picture = tmp_path / "pic" / "stairs.png"
    old_umask = os.umask(0o022)
    try:
        code, out, err = _run(["show", str(graph_path), "-o", str(picture)], capsys)
    finally:
        os.umask(old_umask)
    assert code == 0, err
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in picture.parent.iterdir() if p.name != "stairs.png"]  # no temp left
    assert picture.stat().st_mode & 0o777 == 0o644  # the usual mode, not mkstemp's 0600


def test_show_object_and_mesh_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    picture = tmp_path / "cyl.png"
    code, _, err = _run(["show", "cylinder", "-o", str(picture), "--area-res-mm", "15"], capsys)
    assert code == 0, err
    assert picture.stat().st_size > 10_000
    mesh_file = tmp_path / "mug_mm.ply"
    mug = load_builtin("mug")
    mug.apply_scale(1000.0)
    mug.export(str(mesh_file))
    argv = ["build", str(mesh_file), "--units", "mm", "--json", "--area-res-mm", "20"]
    code, out, err = _run(argv, capsys)
    assert code == 0, err
    report = json.loads(out)
    assert report["object"] == "mug_mm" and report["nodes"] > 50


@pytest.mark.sim
def test_demo(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_dir = tmp_path / "demo"
    code, out, err = _run(["demo", "--out-dir", str(out_dir)], capsys)
    assert code == 0, err
    assert (out_dir / "two-posts.npz").stat().st_size > 0
    assert (out_dir / "two-posts.png").read_bytes()[:4] == b"\x89PNG"
    assert "two-posts" in out and str(out_dir / "two-posts.png") in out
    import imageio.v2 as imageio

    from dmg_gym.cli._demo_sim import VIDEO_SIZE

    video = next(out_dir.glob("two-posts-expert.*"))  # MP4, or GIF without ffmpeg
    reader = imageio.get_reader(video)
    try:
        first = np.asarray(reader.get_data(0))
    finally:
        reader.close()
    assert VIDEO_SIZE == (640, 480) and first.shape[:2] == (480, 640)


def test_console_script_subprocess(tmp_path: Path) -> None:
    ok = subprocess.run(
        [str(CONSOLE_SCRIPT), "build", "stairs", "--json"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["object"] == "stairs"
    bad = subprocess.run(
        [str(CONSOLE_SCRIPT), "build", "stairs", "--area-res-mm", "-1"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    _assert_one_error_line(bad.returncode, bad.stderr, "--area-res-mm")
    assert shutil.which("dmg-gym", path=str(CONSOLE_SCRIPT.parent)) is not None
