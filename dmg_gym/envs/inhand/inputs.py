"""Strict checks of YumiInHand-v0's actions and constructor arguments.

Every bad input fails at the boundary with an error naming the field and what it accepts,
instead of a numpy broadcast error deep in a primitive or a silently truncated field.
"""

from __future__ import annotations

from collections.abc import Mapping
from numbers import Integral
from typing import Any

import numpy as np
import numpy.typing as npt

from dmg_gym.envs.inhand.second_motion import REGRASP_DIM
from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]
#: Number of primitive types: 0 translation, 1 rotation, 2 regrasp.
N_TYPES = 3
#: Shape of every ``Box`` field of an action.
ACTION_SHAPES: dict[str, tuple[int, ...]] = {
    "translation_m": (3,),
    "rotation_rad": (1,),
    "regrasp": (REGRASP_DIM,),
}
#: Length of a regrasp without ``S2`` (accepted and padded with zeros).
LEGACY_REGRASP_DIM = 12
ACTION_KEYS = frozenset({"type", *ACTION_SHAPES})
SIDES = ("left", "right")


def parse_action(action: Any) -> tuple[int, dict[str, FloatArray]]:
    """Check an action and return its type and float64 copies of its ``Box`` fields.

    Args:
        action: A mapping with exactly the keys ``type``, ``translation_m``, ``rotation_rad``
            and ``regrasp``.

    Returns:
        ``(kind, fields)``: the primitive type 0, 1 or 2 and the three fields, ``regrasp``
        always of :data:`REGRASP_DIM` values (a 12-value one padded with zeros).

    Raises:
        ValueError: A key is missing or extra, ``type`` is not an integer 0-2, or a field
            has the wrong shape, a non-real dtype or a NaN/inf value.
    """
    if not isinstance(action, Mapping):
        raise ValueError(
            "YumiInHand-v0 actions are dicts with keys "
            f"{sorted(ACTION_KEYS)}, got {type(action).__name__}"
        )
    keys = set(action)
    if keys != ACTION_KEYS:
        missing = sorted(ACTION_KEYS - keys)
        extra = sorted(map(str, keys - ACTION_KEYS))
        raise ValueError(
            f"YumiInHand-v0 actions are dicts with keys {sorted(ACTION_KEYS)}: "
            f"missing {missing}, extra {extra}"
        )
    kind = action_type(action["type"])
    fields = {k: _box_field(k, action[k], shape) for k, shape in ACTION_SHAPES.items()}
    return kind, fields


def action_type(value: Any) -> int:
    """``action["type"]`` as a python int if it is an integer 0, 1 or 2.

    Python and numpy integers and 0-d or one-element integer arrays are accepted; floats
    (even ``1.0``) and booleans are not, as for Gymnasium's ``Discrete(3)``.
    """
    what = "action['type'] must be an integer 0 (translation), 1 (rotation) or 2 (regrasp)"
    if isinstance(value, bool | np.bool_):
        raise ValueError(f"{what}, got the boolean {value!r}")
    if isinstance(value, Integral):
        kind = int(value)
    else:
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{what}, got {value!r}") from exc
        if arr.size != 1 or arr.dtype.kind not in "iu":
            raise ValueError(f"{what}, got {value!r} (dtype {arr.dtype}, shape {arr.shape})")
        kind = int(arr.reshape(-1)[0])
    if not 0 <= kind < N_TYPES:
        raise ValueError(f"{what}, got {kind}")
    return kind


def _box_field(name: str, value: Any, shape: tuple[int, ...]) -> FloatArray:
    """A float64 copy of action field ``name`` after checking shape, dtype and values."""
    accepted = (
        f"{shape} or the legacy ({LEGACY_REGRASP_DIM},) without S2"
        if name == "regrasp"
        else f"{shape}"
    )
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nested lists
        raise ValueError(f"action[{name!r}] must be a real array of shape {accepted}") from exc
    if arr.dtype.kind not in "iuf":
        raise ValueError(
            f"action[{name!r}] must be a real (integer or float) array of shape {accepted}, "
            f"got dtype {arr.dtype}"
        )
    if name == "regrasp" and arr.shape == (LEGACY_REGRASP_DIM,):
        arr = np.concatenate([arr.astype(np.float64), np.zeros(REGRASP_DIM - LEGACY_REGRASP_DIM)])
    if arr.shape != shape:
        raise ValueError(f"action[{name!r}] must have shape {accepted}, got shape {arr.shape}")
    out = np.array(arr, dtype=np.float64)
    if not np.isfinite(out).all():
        raise ValueError(f"action[{name!r}] must be finite (no NaN/inf), got {out.tolist()}")
    return out


def check_kwargs(
    *,
    holding_side: Any,
    frame_skip: Any,
    settle_steps: Any,
    width: Any,
    height: Any,
    camera_name: Any,
    render_mode: Any,
    render_modes: tuple[str, ...] | list[str],
    push_policy: Any,
    flags: Mapping[str, Any],
) -> None:
    """Check YumiInHand-v0's constructor arguments (ranges in the messages).

    Raises:
        InvalidParameterError: An argument has the wrong type or is out of its range.
    """
    if holding_side not in SIDES:
        raise InvalidParameterError(f"holding_side must be one of {SIDES}, got {holding_side!r}")
    _check_int("frame_skip", frame_skip, 1)
    _check_int("settle_steps", settle_steps, 0)
    _check_int("width", width, 1)
    _check_int("height", height, 1)
    if not isinstance(camera_name, str) or not camera_name:
        raise InvalidParameterError(f"camera_name must be a camera's name, got {camera_name!r}")
    if render_mode is not None and render_mode not in render_modes:
        raise InvalidParameterError(
            f"render_mode must be None or one of {tuple(render_modes)}, got {render_mode!r}"
        )
    if push_policy is not None and not isinstance(push_policy, str):
        raise InvalidParameterError(
            f"push_policy must be None or the path of a model.zip, got {push_policy!r}"
        )
    for name, value in flags.items():
        if not isinstance(value, bool | np.bool_):
            raise InvalidParameterError(f"{name} must be True or False, got {value!r}")


def _check_int(name: str, value: Any, minimum: int) -> None:
    """Refuse anything but an integer (python or numpy, not bool) of at least ``minimum``."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, Integral):
        raise InvalidParameterError(
            f"{name} must be an integer >= {minimum}, got {value!r} ({type(value).__name__})"
        )
    if int(value) < minimum:
        raise InvalidParameterError(f"{name} must be an integer >= {minimum}, got {value}")
