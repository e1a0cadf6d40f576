"""The wheel holds every package, the assets, py.typed and the console script, and works."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("planners", "dmg_gym", "training")
_PIP_WHEEL = (sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q")
_IGNORE = shutil.ignore_patterns(
    ".git", "__pycache__", "*.pyc", "build", "dist", "*.egg-info", ".*_cache", "runs", "out"
)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Build the wheel from a copy of the work tree (the build leaves no files in the repo)."""
    base = tmp_path_factory.mktemp("wheel")
    src = base / "src"
    shutil.copytree(ROOT, src, ignore=_IGNORE)
    subprocess.run(
        [*_PIP_WHEEL, "-w", str(base / "dist"), str(src)],
        check=True,
        capture_output=True,
        text=True,
    )
    (found,) = (base / "dist").glob("dmg_gym-*.whl")
    return found


def test_wheel_contents(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for package in PACKAGES:
        assert f"{package}/__init__.py" in names
        assert f"{package}/py.typed" in names
    # every Python package of the source tree is in the wheel with every module
    for package in PACKAGES:
        for module in (ROOT / package).rglob("*.py"):
            rel = module.relative_to(ROOT).as_posix()
            if (module.parent / "__init__.py").exists():
                assert rel in names, f"{rel} is missing from the wheel (pyproject packages?)"
    # the top-level assets/ folder is the package dmg_gym.assets: every model file ships
    for asset in (ROOT / "assets").rglob("*"):
        if asset.suffix in {".xml", ".stl", ".obj", ".png", ".md"}:
            rel = "dmg_gym/assets/" + asset.relative_to(ROOT / "assets").as_posix()
            assert rel in names, f"{rel} is missing from the wheel"
    assert not any(n.startswith(("tests/", "bench/")) for n in names)
    (entry_points,) = [n for n in names if n.endswith(".dist-info/entry_points.txt")]
    text = zipfile.ZipFile(wheel).read(entry_points).decode()
    assert "[console_scripts]" in text and "dmg-gym = dmg_gym.cli:main" in text


def test_installed_wheel_runs_outside_the_source_tree(wheel: Path, tmp_path: Path) -> None:
    venv = tmp_path / "venv"
    subprocess.run(
        [sys.executable, "-m", "venv", "--system-site-packages", str(venv)],
        check=True,
        capture_output=True,
    )
    python = venv / "bin" / "python"
    # Dependencies come from the dev venv's site-packages via a plain path entry (its own
    # .pth files, e.g. the editable install of this repo, are not processed that way).
    site = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    (Path(site) / "_dev_venv_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        # --ignore-installed: the dev venv (on the path above) may hold dmg-gym already;
        # install into this venv anyway, without touching that one.
        [
            *(str(python), "-m", "pip", "install", "--no-deps", "--no-index"),
            *("--ignore-installed", "-q", str(wheel)),
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    env = {k: v for k, v in os.environ.items() if k not in {"PYTHONPATH", "VIRTUAL_ENV"}}
    run_dir = tmp_path / "elsewhere"
    run_dir.mkdir()
    out = subprocess.run(
        [str(venv / "bin" / "dmg-gym"), "build", "box", "--json"],
        cwd=run_dir,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    report = json.loads(out.stdout)
    assert report["object"] == "box" and report["nodes"] > 0
    where = subprocess.run(
        [str(python), "-c", "import planners, dmg_gym; print(planners.__file__, dmg_gym.__file__)"],
        cwd=run_dir,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    # imported from the installed wheel, not from the source tree
    assert str(ROOT) not in where and where.count(str(venv)) == 2
