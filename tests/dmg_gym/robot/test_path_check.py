"""Predicted joint path of a straight TCP motion: refused where the way leaves the joint range.

A gantry of three slides (x, y, z) and a wrist of three hinges (z, then y, then x) has a
unique joint solution for each pose when its y and x hinges are kept within +-1 rad (the
Z-Y-X Euler angles): turning the TCP about z is the z hinge alone, and no other joint can
stand in for it. Its z hinge stops at +-3 rad, short of a half turn.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from dmg_gym.robot.ik import ArmIK
from dmg_gym.robot.path_check import PathParams, Segment, predict_path
from planners.errors import InvalidParameterError

_SLIDE = '<joint name="{n}" type="slide" axis="{a}" range="-0.5 0.5" limited="true"/>'
_HINGE = '<joint name="{n}" type="hinge" axis="{a}" range="-{r} {r}" limited="true"/>'
_BALL = '<geom type="sphere" size="0.01" mass="0.1"/>'
GANTRY_XML = f"""
<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body>{_SLIDE.format(n="x", a="1 0 0")}{_BALL}
      <body>{_SLIDE.format(n="y", a="0 1 0")}{_BALL}
        <body>{_SLIDE.format(n="z", a="0 0 1")}{_BALL}
          <body>{_HINGE.format(n="rz", a="0 0 1", r=3.0)}{_BALL}
            <body>{_HINGE.format(n="ry", a="0 1 0", r=1.0)}{_BALL}
              <body>{_HINGE.format(n="rx", a="1 0 0", r=1.0)}{_BALL}
                <site name="tcp"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""
JOINTS = ("x", "y", "z", "rz", "ry", "rx")


def _rz(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _gantry(rz: float) -> tuple[ArmIK, mujoco.MjData]:
    """The gantry's IK and a state with the slides at 0 and the z hinge at ``rz`` rad."""
    model = mujoco.MjModel.from_xml_string(GANTRY_XML)
    data = mujoco.MjData(model)
    ik = ArmIK(model, "tcp", JOINTS, np.full(6, 3.0))
    data.qpos[ik.qpos_adr[3]] = rz
    return ik, data


def test_a_turn_the_short_way_through_the_hinge_stop_is_refused() -> None:
    # from z hinge 2.5 rad to the pose of -2.5 rad: both inside +-3 rad, but the straight
    # turn between them is the short way, +1.28 rad, through +-pi, beyond the stop
    ik, data = _gantry(2.5)
    seg = Segment(np.zeros(3), _rz(-2.5), 0.1)
    pred = predict_path(ik, data, np.zeros(3), _rz(2.5), [seg])
    assert not pred.ok(PathParams())
    assert pred.min_margin_rad < 0.05 and pred.q[3] > 2.9  # the z hinge nears its stop
    # without the margin, the hinge stops at the IK's own margin and the TCP falls behind
    no_margin = PathParams(limit_margin_rad=0.0)
    data.qpos[ik.qpos_adr[3]] = 2.5
    pred = predict_path(ik, data, np.zeros(3), _rz(2.5), [seg], no_margin)
    assert not pred.ok(no_margin)
    assert pred.max_rot_error_rad > 0.02
    assert pred.q[3] == pytest.approx(3.0 - ik.params.limit_margin, abs=1e-3)


def test_a_turn_inside_the_range_is_accepted_and_ends_at_the_known_joints() -> None:
    ik, data = _gantry(2.5)
    target = np.array([0.1, -0.05, 0.2])
    segs = [Segment(target, _rz(1.0), 0.1), Segment(np.zeros(3), None, 0.02)]
    pred = predict_path(ik, data, np.zeros(3), _rz(2.5), segs)
    assert pred.ok(PathParams()), pred
    # the z hinge stays within 1.0..2.5 rad, the z slide within 0..0.2 m of its 0.5 m end
    assert pred.min_margin_rad == pytest.approx(0.3, abs=1e-3)
    # the only solution of the last pose: slides at 0, z hinge at 1 rad, the others at 0
    np.testing.assert_allclose(pred.q, [0.0, 0.0, 0.0, 1.0, 0.0, 0.0], atol=2e-3)
    np.testing.assert_allclose(pred.pos, np.zeros(3))
    np.testing.assert_allclose(pred.mat, _rz(1.0), atol=1e-9)


def test_a_slide_past_its_end_fails_to_track() -> None:
    # the x slide stops at 0.5 m (0.48 m with the IK's margin): a line to 0.6 m falls behind
    ik, data = _gantry(0.0)
    no_margin = PathParams(limit_margin_rad=0.0)
    seg = Segment(np.array([0.6, 0.0, 0.0]), None, 0.1)
    pred = predict_path(ik, data, np.zeros(3), np.eye(3), [seg], no_margin)
    assert not pred.ok(no_margin)
    assert pred.max_pos_error_m > 0.002
    assert pred.q[0] == pytest.approx(0.5 - ik.params.limit_margin, abs=1e-3)


def test_bad_inputs_are_refused() -> None:
    ik, data = _gantry(0.0)
    with pytest.raises(InvalidParameterError):
        predict_path(ik, data, np.zeros(3), np.eye(3), [Segment(np.ones(3), None, 0.0)])
    with pytest.raises(InvalidParameterError):
        predict_path(ik, data, np.zeros(3), np.eye(3), [Segment(np.full(3, np.nan), None, 0.1)])
    with pytest.raises(InvalidParameterError):
        predict_path(ik, data, np.full(3, np.inf), np.eye(3), [])
    for bad in ({"step_m": 0.0}, {"max_pos_error_m": math.nan}, {"limit_margin_rad": -0.1}):
        with pytest.raises(InvalidParameterError):
            PathParams(**bad)
    # no motion: the start state as it is
    pred = predict_path(ik, data, np.zeros(3), np.eye(3), [])
    assert pred.ok(PathParams()) and pred.max_pos_error_m == 0.0
