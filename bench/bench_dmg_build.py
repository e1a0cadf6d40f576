"""DMG build time vs. Table I of the paper, cell by cell; prints one JSON report.

Run: ``python bench/bench_dmg_build.py [--repeats N] [--first-compile] [--objects mug]``.

Warm: medians over N builds after one warm-up build in this process. Cold: a fresh
interpreter that imports the package and builds once (numba loads its cached kernels from
disk); with ``--first-compile`` also one with an empty numba cache (the very first compile).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from planners.dmg.build import build_dmg
from planners.dmg.params import DmgParams
from planners.mesh.objects import load_builtin

TABLE = Path(__file__).resolve().parents[1].parent / "shared/reference/paper_table1.json"
OBJECTS = {"stairs": "stairs", "two-posts": "two-posts", "mug": "ycb-mug"}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--first-compile", action="store_true", help="also time an empty cache")
    ap.add_argument(
        "--objects",
        default=",".join(OBJECTS),
        help=f"comma-separated subset of {','.join(OBJECTS)} (default: all)",
    )
    args = ap.parse_args()
    chosen = args.objects.split(",")
    unknown = sorted(set(chosen) - set(OBJECTS))
    if unknown:
        print(f"error: unknown objects {unknown}; choose from {list(OBJECTS)}", file=sys.stderr)
        return 2
    if not TABLE.is_file():
        print(f"error: paper table {TABLE} not found (expected shared/reference/)", file=sys.stderr)
        return 2
    table = json.loads(TABLE.read_text())
    rows = {(r["object"], int(r["area_res"])): r for r in table["rows"]}
    cells: list[dict[str, Any]] = []
    load_start = round(os.getloadavg()[0], 2)
    for ours, theirs in OBJECTS.items():
        if ours not in chosen:
            continue
        mesh = load_builtin(ours)
        for res_mm in (10, 15, 20):
            for angle_deg in (5, 20):
                params = DmgParams.from_edge_units(area_res_mm=res_mm, angle_res_deg=angle_deg)
                build_dmg(mesh, params, ours)  # warm-up
                runs, cpu = [], []
                for _ in range(args.repeats):
                    c0 = time.process_time()
                    runs.append(build_dmg(mesh, params, ours))
                    cpu.append(time.process_time() - c0)
                med = {
                    k: statistics.median(g.timings_s[k] for g in runs) for k in runs[0].timings_s
                }
                g = runs[0]
                row = rows[(theirs, res_mm)]
                paper_ref = float(row["refinement"][str(angle_deg)])
                paper_total = float(row["segmentation"]) + paper_ref
                cells.append(
                    {
                        "object": ours,
                        "paper_object": theirs,
                        "area_res_mm": res_mm,
                        "angle_res_deg": angle_deg,
                        "ours_s": {k: round(v, 6) for k, v in med.items()},
                        "paper_s": {
                            "segmentation": row["segmentation"],
                            "refinement": paper_ref,
                            "total": round(paper_total, 6),
                        },
                        "ours_total_cpu_s": round(statistics.median(cpu), 6),
                        "speedup_total": round(paper_total / med["total"], 1),
                        "speedup_total_cpu": round(paper_total / statistics.median(cpu), 1),
                        "speedup_segmentation": round(
                            float(row["segmentation"]) / (med["sampling"] + med["segmentation"]), 1
                        ),
                        "speedup_refinement": round(paper_ref / med["refinement"], 1),
                        "mean_area_diameter_over_r_area": round(
                            float(g.area_diameters_m.mean()) / params.area_res_m, 3
                        ),
                        "areas": g.n_areas,
                        "nodes": g.n_nodes,
                        "edges": g.n_edges,
                        "components": g.n_components,
                    }
                )
    cold = [
        _cold(name, res, False) for name, res in (("stairs", 10), ("mug", 10)) if name in chosen
    ]
    if args.first_compile and "mug" in chosen:
        cold.append(_cold("mug", 10, True))
    report = {
        "benchmark": "dmg_build",
        "objects": chosen,
        "repeats": args.repeats,
        "cpus": os.cpu_count(),
        "load_average_1min_at_end": round(os.getloadavg()[0], 2),
        "note": "ours: median wall time (sampling + segmentation + refinement) from the "
        "trimesh mesh, after one warm-up build; our 'segmentation' speedup counts sampling + "
        "segmentation; ours_total_cpu_s is the process CPU time (less sensitive to other "
        "load, but counts both threads when the finger test runs on 2 cores); "
        "cold_fresh_process: a new interpreter's import and first build",
        "load_average_1min_at_start": load_start,
        "cells": cells,
        "cold_fresh_process": cold,
        "min_speedup_total": min(c["speedup_total"] for c in cells),
        "cells_at_least_100x": sum(c["speedup_total"] >= 100 for c in cells),
        "n_cells": len(cells),
        "all_cells_at_least_100x": all(c["speedup_total"] >= 100 for c in cells),
    }
    print(json.dumps(report, indent=1))
    return 0


_COLD = """
import json, sys, time
t0, c0 = time.perf_counter(), time.process_time()
from planners.dmg.build import build_dmg
from planners.mesh.objects import load_builtin
from planners.dmg.params import DmgParams
t1 = time.perf_counter()
mesh = load_builtin(sys.argv[1])
params = DmgParams.from_edge_units(area_res_mm=float(sys.argv[2]), angle_res_deg=5)
t2, c2 = time.perf_counter(), time.process_time()
g = build_dmg(mesh, params, sys.argv[1])
t3, c3 = time.perf_counter(), time.process_time()
print(json.dumps({"import_s": t1 - t0, "first_build_wall_s": t3 - t2,
                  "first_build_cpu_s": c3 - c2, "first_build_timings_s": g.timings_s,
                  "second_build_total_s": build_dmg(mesh, params, sys.argv[1]).timings_s["total"]}))
"""


def _cold(name: str, res_mm: int, empty_cache: bool) -> dict[str, Any]:
    """One build in a fresh interpreter (numba's cache on disk, or an empty one)."""
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as tmp:
        if empty_cache:
            env["NUMBA_CACHE_DIR"] = tmp
        out = subprocess.run(
            [sys.executable, "-c", _COLD, name, str(res_mm)],
            capture_output=True,
            text=True,
            check=True,
            env=env,
        ).stdout
    row = json.loads(out)
    rounded = {k: round(v, 4) if isinstance(v, float) else v for k, v in row.items()}
    rounded["first_build_timings_s"] = {
        k: round(v, 4) for k, v in row["first_build_timings_s"].items()
    }
    return {
        "object": name,
        "area_res_mm": res_mm,
        "angle_res_deg": 5,
        "numba_cache": "empty (first compile)" if empty_cache else "on disk",
        **rounded,
    }


if __name__ == "__main__":
    raise SystemExit(main())
