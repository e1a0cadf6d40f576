"""Primitive sequences: exact start/goal, rotation sums, simplification."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planners.errors import PlanningError
from planners.planning.primitives import (
    Rotation,
    Translation,
    build_primitives,
    primitive_from_dict,
    simplify,
    total_rotation,
    total_translation,
)

RES = math.radians(5.0)


def test_translations_sum_exactly_from_start_to_goal_and_rotations_to_goal_angle() -> None:
    rng = np.random.default_rng(0)
    for _ in range(100):
        m = int(rng.integers(1, 8))
        contacts = rng.normal(size=(m + 1, 3)) * 0.02
        rot = rng.integers(-10, 10, size=m + 1)
        start = float(rng.uniform(0, 2 * math.pi))
        sb = round(start / RES)
        goal_bin = (sb + int(rot.sum())) % 72
        goal = goal_bin * RES + float(rng.uniform(-0.5, 0.5)) * RES
        prims = build_primitives(contacts, rot, start, goal, RES, start_bin=sb, goal_bin=goal_bin)
        for seq in (prims, simplify(prims)):
            assert np.allclose(total_translation(seq), contacts[-1] - contacts[0], atol=1e-9)
            diff = math.remainder(total_rotation(seq) - (goal - start), 2 * math.pi)
            assert abs(diff) < 1e-9


def test_primitives_alternate_rotation_first_and_last() -> None:
    prims = build_primitives(np.zeros((3, 3)) + np.arange(3)[:, None], [1, 0, 2], 0.0, 3 * RES, RES)
    kinds = [type(p).__name__ for p in prims]
    assert kinds == ["Rotation", "Translation", "Rotation", "Translation", "Rotation"]


def test_simplify_merges_collinear_translations_without_rotation_between() -> None:
    x = np.array([0.01, 0.0, 0.0])
    prims = [
        Rotation(0.0),
        Translation(x),
        Rotation(0.0),
        Translation(2 * x),
        Rotation(0.0),
        Translation(x),
    ]
    out = simplify(prims)
    assert len(out) == 1 and isinstance(out[0], Translation)
    assert np.allclose(out[0].vector_in_object, 4 * x, atol=1e-12)


def test_simplify_keeps_translations_split_by_a_rotation_or_a_turn() -> None:
    x, y = np.array([0.01, 0, 0.0]), np.array([0, 0.01, 0.0])
    out = simplify([Translation(x), Rotation(0.1), Translation(x)])
    assert [type(p) for p in out] == [Translation, Rotation, Translation]
    out = simplify([Translation(x), Translation(y)])
    assert len(out) == 2
    out = simplify([Translation(x), Translation(-x * 0.5)])  # opposite: not merged
    assert len(out) == 2


def test_simplify_drops_zero_primitives_and_sums_rotations() -> None:
    out = simplify([Rotation(0.1), Rotation(0.2), Translation(np.zeros(3)), Rotation(-0.3)])
    assert out == []


def test_json_round_trip_and_units() -> None:
    r = Rotation(math.radians(30.0))
    d = r.to_dict()
    assert d["type"] == "rotation" and d["angle_deg"] == pytest.approx(30.0)
    assert primitive_from_dict(d) == r
    assert primitive_from_dict({"type": "rotation", "angle_deg": 90.0}).angle_rad == pytest.approx(
        math.pi / 2
    )
    t = Translation(np.array([0.001, 0.002, 0.003]))
    assert primitive_from_dict(t.to_dict()) == t
    with pytest.raises(PlanningError):
        primitive_from_dict({"type": "jump"})
