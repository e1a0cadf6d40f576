"""Carries near a half turn go through a planned half-way pose, both ways round."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dmg_gym.envs.common.pusher_volumes import axis_rotation
from dmg_gym.envs.inhand.handover_path import CARRY_SPLIT_RAD, carry_vias
from dmg_gym.robot.ik import orientation_error

Z = np.array([0.0, 0.0, 1.0])


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(orientation_error(a, b)))


@pytest.mark.parametrize("turn_deg", [0.0, 90.0, 170.0])
def test_a_turn_clear_of_a_half_turn_is_carried_straight(turn_deg: float) -> None:
    start = (np.zeros(3), np.eye(3))
    give = (np.array([0.1, 0.0, 0.0]), axis_rotation(Z, math.radians(turn_deg)))
    assert carry_vias(start, give) == [None]


@pytest.mark.parametrize("turn_deg", [179.99, 180.0, -179.99, 177.0])
def test_a_half_turn_gets_two_vias_a_quarter_turn_from_both_ends(turn_deg: float) -> None:
    start = (np.array([0.3, 0.1, 0.2]), axis_rotation(np.array([1.0, 0.0, 0.0]), 0.4))
    give_mat = axis_rotation(Z, math.radians(turn_deg)) @ start[1]
    give = (np.array([0.4, -0.1, 0.2]), give_mat)
    vias = carry_vias(start, give)
    assert len(vias) == 2 and all(v is not None for v in vias)
    short, long = vias
    assert short is not None and long is not None
    turn = math.radians(abs(turn_deg))
    # half the short way and half the long way round, about the turn's own axis (world z)
    for via, half in ((short, turn / 2.0), (long, math.pi - turn / 2.0)):
        np.testing.assert_allclose(via[0], [0.35, 0.0, 0.2])
        assert _angle(start[1], via[1]) == pytest.approx(half, abs=1e-6)
        assert _angle(via[1], give_mat) == pytest.approx(half, abs=1e-6)
        axis = orientation_error(start[1], via[1])
        assert abs(axis @ Z) == pytest.approx(np.linalg.norm(axis), abs=1e-6)
    # the two ways round are opposite: they meet only at the ends
    assert _angle(short[1], long[1]) == pytest.approx(math.pi, abs=1e-6)
    assert turn > CARRY_SPLIT_RAD


def test_a_non_finite_pose_gets_no_half_way_pose() -> None:
    # left to predict_path, which refuses non-finite poses with a clear error
    start = (np.zeros(3), np.eye(3))
    give = (np.zeros(3), np.full((3, 3), np.nan))
    assert carry_vias(start, give) == [None]
