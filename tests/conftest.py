"""Suite-wide rule: a test that builds an env or steps MuJoCo physics is marked ``sim``.

When the run deselects ``sim`` tests (``pytest -m "not sim"``, the pure tests), every test it
keeps runs with MuJoCo's step functions and Gymnasium's ``MujocoEnv`` constructor replaced by
ones that fail with the fix, so an unmarked simulating test fails at once instead of slowing
the pure run down. Other runs are untouched.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

_STEP_FUNCTIONS = ("mj_step", "mj_step1", "mj_step2")


def _selects_pure_tests(config: pytest.Config) -> bool:
    return "sim" in (config.getoption("markexpr") or "")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None) -> Iterator[None]:
    """Refuse simulation for the whole protocol (setup, call, teardown) of an unmarked test."""
    if item.get_closest_marker("sim") is not None or not _selects_pure_tests(item.config):
        yield
        return
    import mujoco
    from gymnasium.envs.mujoco.mujoco_env import MujocoEnv

    def refuse(*_args: Any, **_kwargs: Any) -> None:
        raise RuntimeError(
            f"{item.nodeid} builds an env or steps MuJoCo physics: mark it @pytest.mark.sim"
        )

    saved = {name: getattr(mujoco, name) for name in _STEP_FUNCTIONS}
    saved_init = MujocoEnv.__init__
    for name in _STEP_FUNCTIONS:
        setattr(mujoco, name, refuse)
    MujocoEnv.__init__ = refuse  # type: ignore[method-assign]
    try:
        yield
    finally:
        for name, fn in saved.items():
            setattr(mujoco, name, fn)
        MujocoEnv.__init__ = saved_init  # type: ignore[method-assign]
