"""``dmg-gym --version`` and ``dmg-gym objects``: sizes, JSON, DMG counts, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dmg_gym.cli import main, package_version
from planners.mesh.objects import BUILTIN_OBJECTS
from planners.mesh.procedural import own_objects

tomllib = pytest.importorskip("tomllib")  # Python 3.11+
ROOT = Path(__file__).resolve().parents[3]


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's --version and usage errors
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def test_version_prints_the_project_version(capsys: pytest.CaptureFixture[str]) -> None:
    with (ROOT / "pyproject.toml").open("rb") as f:
        version = tomllib.load(f)["project"]["version"]
    code, out, _ = _run(["--version"], capsys)
    assert code == 0 and out.strip() == f"dmg-gym {version}"
    assert package_version() == version


def test_version_falls_back_to_pyproject(monkeypatch: pytest.MonkeyPatch) -> None:
    from importlib import metadata

    def missing(name: str) -> str:
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(metadata, "version", missing)
    with (ROOT / "pyproject.toml").open("rb") as f:
        assert package_version() == tomllib.load(f)["project"]["version"]


def test_objects_json_lists_builtins_and_own_set(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(["objects", "--json"], capsys)
    rows = json.loads(out)
    assert code == 0
    assert [r["name"] for r in rows] == [*BUILTIN_OBJECTS, *("own:" + n for n in own_objects())]
    box = rows[BUILTIN_OBJECTS.index("box")]
    # objects.md: the box is 60 x 40 x 30 mm
    assert box["kind"] == "built-in" and sorted(box["extents_mm"]) == [30.0, 40.0, 60.0]
    assert box["volume_mm3"] == pytest.approx(60 * 40 * 30)
    assert all("dmg_nodes" not in r for r in rows)
    assert all(40.0 <= max(r["extents_mm"]) <= 150.0 for r in rows if r["kind"] == "own")


def test_objects_table_and_dmg_nodes(capsys: pytest.CaptureFixture[str]) -> None:
    from planners.dmg.build import build_dmg
    from planners.dmg.params import DmgParams
    from planners.mesh.objects import load_builtin

    code, out, _ = _run(["objects", "box", "--dmg"], capsys)
    lines = out.strip().splitlines()
    nodes = build_dmg(load_builtin("box"), DmgParams(), name="box").n_nodes
    assert code == 0 and len(lines) == 2 and "DMG nodes" in lines[0]
    assert lines[1].split()[0] == "box" and "60 x 40 x 30" in lines[1]
    assert lines[1].split()[-1] == str(nodes)
    assert lines[1].split()[-3] == "72.0"  # cm^3


def test_objects_unknown_name_is_one_error_line(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(["objects", "teapot"], capsys)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and out == "" and len(lines) == 1
    assert lines[0].startswith("error:") and "'teapot'" in lines[0]
