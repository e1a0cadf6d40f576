from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from planners.atomic import atomic_path, atomic_write_bytes, atomic_write_text


def test_write_replaces_with_usual_mode(tmp_path: Path) -> None:
    target = tmp_path / "sub" / "out.txt"
    atomic_write_text(target, "one")
    atomic_write_text(target, "two")
    assert target.read_text() == "two"
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~umask
    assert [p.name for p in target.parent.iterdir()] == ["out.txt"]


def test_failure_keeps_old_content_and_leaves_no_temp(tmp_path: Path) -> None:
    target = tmp_path / "out.bin"
    atomic_write_bytes(target, b"old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("interrupted")
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.bin"]


def test_suffix_of_temp_file(tmp_path: Path) -> None:
    with atomic_path(tmp_path / "picture.png") as tmp:
        assert tmp.suffix == ".png"
        tmp.write_bytes(b"x")
    with atomic_path(tmp_path / "model.zip", suffix=".tmp.zip") as tmp:
        assert tmp.name.endswith(".tmp.zip")
        tmp.write_bytes(b"x")
