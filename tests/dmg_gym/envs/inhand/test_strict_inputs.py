"""YumiInHand-v0 refuses malformed actions and constructor arguments with named errors."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401  (registers the envs)
from dmg_gym.envs.inhand.inputs import action_type, parse_action
from planners.errors import InvalidParameterError

ENV_ID = "dmg_gym/YumiInHand-v0"


def _action(**over: Any) -> dict[str, Any]:
    a: dict[str, Any] = {
        "type": 0,
        "translation_m": np.zeros(3),
        "rotation_rad": np.zeros(1),
        "regrasp": np.zeros(16),
    }
    a.update(over)
    return a


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("rotation_rad", [0.1, 0.2], r"action\['rotation_rad'\] must have shape \(1,\)"),
        ("translation_m", [0.0, 0.01], r"action\['translation_m'\] must have shape \(3,\)"),
        ("translation_m", np.zeros((1, 3)), r"'translation_m'.*shape \(3,\), got shape \(1, 3\)"),
        ("regrasp", np.zeros(15), r"action\['regrasp'\] must have shape \(16,\) or the legacy"),
        ("regrasp", np.zeros(12, dtype=complex), r"'regrasp'.*real.*complex"),
        ("translation_m", ["a", "b", "c"], r"'translation_m'.*real"),
        ("translation_m", np.array([0.0, np.nan, 0.0]), r"'translation_m'.*finite"),
        ("rotation_rad", np.array([np.inf]), r"'rotation_rad'.*finite"),
        ("translation_m", [[0.0], [1.0, 2.0]], r"'translation_m'.*shape \(3,\)"),
    ],
)
def test_bad_field_names_field_and_shape(field: str, value: Any, expected: str) -> None:
    with pytest.raises(ValueError, match=expected):
        parse_action(_action(**{field: value}))


@pytest.mark.parametrize("bad", [1.5, 1.0, 3, -1, True, np.array([0, 1]), "1", None, np.float64(2)])
def test_type_must_be_an_integer_0_to_2(bad: Any) -> None:
    with pytest.raises(ValueError, match=r"action\['type'\] must be an integer 0"):
        action_type(bad)


@pytest.mark.parametrize(
    ("good", "kind"),
    [(0, 0), (2, 2), (np.int64(1), 1), (np.uint8(2), 2), (np.array(1), 1), (np.array([2]), 2)],
)
def test_integer_types_accepted(good: Any, kind: int) -> None:
    assert action_type(good) == kind


def test_missing_and_extra_keys_are_named() -> None:
    a = _action(extra=1)
    del a["regrasp"]
    with pytest.raises(ValueError, match=r"missing \['regrasp'\], extra \['extra'\]"):
        parse_action(a)
    with pytest.raises(ValueError, match="dicts with keys"):
        parse_action([0, np.zeros(3)])


def test_valid_fields_parse_to_float64_copies() -> None:
    t = np.array([0.0, 0.01, 0.02])
    kind, fields = parse_action(
        _action(type=np.int64(2), translation_m=t, rotation_rad=[1], regrasp=list(range(12)))
    )
    assert kind == 2
    assert fields["rotation_rad"].dtype == np.float64 and fields["rotation_rad"][0] == 1.0
    # a 12-value regrasp is one without S2: the S2 slide and turn are zero
    assert np.array_equal(fields["regrasp"], np.r_[np.arange(12.0), np.zeros(4)])
    fields["translation_m"][0] = 5.0  # the caller's array is not the env's working copy
    assert t[0] == 0.0


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        ({"frame_skip": 0}, r"frame_skip must be an integer >= 1, got 0"),
        ({"frame_skip": 2.5}, r"frame_skip must be an integer >= 1"),
        ({"settle_steps": -1}, r"settle_steps must be an integer >= 0"),
        ({"width": 0}, r"width must be an integer >= 1"),
        ({"height": -5}, r"height must be an integer >= 1"),
        ({"holding_side": "middle"}, r"holding_side must be one of \('left', 'right'\)"),
        ({"render_mode": "video"}, r"render_mode must be None or one of"),
        ({"drags": "yes"}, r"drags must be True or False"),
        ({"task": "juggle"}, r"task must be one of"),
        ({"dmg_params": {"angle_step_deg": 10}}, r"dmg_params must be None or a DmgParams"),
    ],
)
def test_bad_kwargs_raise_before_building(kwargs: dict[str, Any], expected: str) -> None:
    # unmarked: under -m "not sim" building the MuJoCo env would fail with another error
    with pytest.raises(InvalidParameterError, match=expected) as err:
        gym.make(ENV_ID, **kwargs)
    assert isinstance(err.value, ValueError)


@pytest.fixture(scope="module")
def env() -> Iterator[Any]:
    e = gym.make(ENV_ID, object="box").unwrapped
    yield e
    e.close()


@pytest.mark.sim
def test_env_step_refuses_bad_actions_and_keeps_state(env: Any) -> None:
    env.reset(seed=0)
    before = env.observation_now()
    with pytest.raises(ValueError, match=r"'rotation_rad'\] must have shape \(1,\)"):
        env.step(_action(type=1, rotation_rad=[0.1, 0.2]))
    with pytest.raises(ValueError, match=r"'translation_m'\] must have shape \(3,\)"):
        env.step(_action(translation_m=[0.0, 0.01]))
    with pytest.raises(ValueError, match=r"action\['type'\] must be an integer"):
        env.step(_action(type=1.5))
    with pytest.raises(ValueError, match=r"missing \['type'\]"):
        env.step({k: v for k, v in _action().items() if k != "type"})
    after = env.observation_now()
    assert all(np.array_equal(before[k], after[k]) for k in before)


@pytest.mark.sim
def test_env_step_accepts_numpy_integer_types(env: Any) -> None:
    env.reset(seed=0)
    # a zero translation returns at once (no physics): the grasp stays where it was
    for kind in (0, np.int64(0), np.array(0), np.array([0])):
        obs, _r, term, trunc, info = env.step(_action(type=kind, regrasp=np.zeros(12)))
        assert not term and not trunc and info["primitive_ok"]
        assert obs["observation"].shape == (17,)
