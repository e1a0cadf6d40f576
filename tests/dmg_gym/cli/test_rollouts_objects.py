"""``dmg-gym rollouts --units`` on a user's meshes: it works, or one ``error:`` line (exit 2)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import trimesh

from dmg_gym.cli import main
from planners.mesh.objects import load_builtin

pytestmark = pytest.mark.sim  # builds envs or steps MuJoCo physics


def _mm(name: str) -> trimesh.Trimesh:
    mesh = load_builtin(name)
    mesh.apply_scale(1000.0)
    return mesh


@pytest.fixture(scope="module")
def meshes(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Mesh files in mm: the box, the stairs without their bottom, two cubes, a crate."""
    root = tmp_path_factory.mktemp("objects")
    stairs = _mm("stairs")
    bottom = (stairs.face_normals[:, 2] < -0.9) & (stairs.triangles_center[:, 2] < 1e-6)
    cube = trimesh.creation.box(extents=[30.0, 30.0, 30.0])
    other = cube.copy()
    other.apply_translation([45.0, 0.0, 0.0])
    made = {
        "box": _mm("box"),
        "open": trimesh.Trimesh(stairs.vertices, stairs.faces[~bottom], process=False),
        "bodies": trimesh.util.concatenate([cube, other]),
        "crate": trimesh.creation.box(extents=[120.0, 120.0, 120.0]),
    }
    paths = {}
    for key, mesh in made.items():
        paths[key] = root / f"{key}_mm.stl"
        mesh.export(str(paths[key]))
    return paths


@pytest.fixture
def datasets(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    return tmp_path


def _rollouts(
    path: Path, dataset_id: str, capsys: pytest.CaptureFixture[str]
) -> tuple[int, str, str]:
    argv = ["rollouts", "--object", str(path), "--units", "mm", "--task", "in-hand"]
    argv += ["--episodes", "1", "--seed", "0", "--no-progress", "--json"]
    code = main([*argv, "--dataset-id", dataset_id])
    out, err = capsys.readouterr()
    return code, out, err


def test_mesh_in_mm(meshes: dict[str, Path], datasets: Path, capsys) -> None:
    import minari

    code, out, err = _rollouts(meshes["box"], "rt/box-mm-v0", capsys)
    assert code == 0 and err == ""
    report = json.loads(out)
    assert report["episodes"] == 1 and report["config"]["units"] == "mm"
    assert report["solved"] == 1
    spec = minari.load_dataset("rt/box-mm-v0").spec.env_spec
    assert spec.kwargs == {"object": str(meshes["box"]), "task": "in-hand", "object_units": "mm"}


@pytest.mark.parametrize(
    ("key", "warning"),
    [
        ("open", "is open (not watertight): closed 1 hole(s)"),
        ("bodies", "has 2 separate bodies; all are kept and treated as one rigid object"),
    ],
)
def test_open_scan_and_several_bodies_work_with_one_warning(
    meshes: dict[str, Path], datasets: Path, capsys, key: str, warning: str
) -> None:
    code, out, err = _rollouts(meshes[key], f"rt/{key}-v0", capsys)
    assert code == 0, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("warning: ") and warning in lines[0]
    assert json.loads(out)["episodes"] == 1


def test_object_too_big_is_one_error_line(meshes: dict[str, Path], datasets: Path, capsys) -> None:
    code, out, err = _rollouts(meshes["crate"], "rt/crate-v0", capsys)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert lines[0].startswith("error: the YuMi gripper cannot hold 'crate_mm': it is too big")
    assert "120 mm apart" in lines[0]
    assert not any(datasets.rglob("*"))  # refused before any folder is made


def test_forgotten_units_is_one_error_line(meshes: dict[str, Path], datasets: Path, capsys) -> None:
    code = main(["rollouts", "--object", str(meshes["box"]), "--episodes", "1", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert err.startswith("error: ") and "did you mean --units mm?" in err


def test_own_object_builds_from_the_cli(capsys) -> None:
    code = main(["build", "own:ring-2", "--json"])
    out, err = capsys.readouterr()
    assert code == 0 and err == ""
    report = json.loads(out)
    assert report["object"] == "own:ring-2" and report["mesh"]["watertight"]
    assert report["mesh"]["bodies"] == 1 and report["nodes"] > 0
