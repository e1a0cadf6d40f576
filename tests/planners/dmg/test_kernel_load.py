"""build_dmg reports the one-time kernel loading apart from the build itself."""

from __future__ import annotations

import json
import subprocess
import sys

SCRIPT = """
import json
from planners.dmg.build import build_dmg
from planners.mesh.objects import load_builtin
mesh = load_builtin("box")
first, second = build_dmg(mesh, name="box"), build_dmg(mesh, name="box")
print(json.dumps([first.timings_s, second.timings_s, first.equals(second)]))
"""


def test_kernel_load_is_reported_once_per_process_and_not_in_total() -> None:
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, check=True
    ).stdout
    first, second, same = json.loads(out.splitlines()[-1])
    assert same
    assert "kernel_load" in first and "kernel_load" not in second
    for t in (first, second):
        stages = t["sampling"] + t["segmentation"] + t["refinement"]
        assert abs(t["total"] - stages) < 1e-3
