"""What the DMG expert uses of an in-hand env: the seam between the expert and the env.

The expert plans on the DMG and asks the env, without simulating, which of its next steps
are executable (:class:`InHandEnvLike`). ``YumiInHand-v0``
(:class:`dmg_gym.envs.inhand.env.YumiInHandEnv`, unwrapped) is one; tests pass partial
fakes, which is why the expert still asks ``hasattr`` for the dry-run queries
(``grasp_assumed``, ``grasp_approachable``, ``takeable_candidates``) before using them.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from typing import TYPE_CHECKING, Literal, Protocol

import numpy as np
import numpy.typing as npt
import trimesh

from planners.dmg.graph import DexterousManipulationGraph
from planners.planning.context import PlannerContext

if TYPE_CHECKING:
    from dmg_gym.envs.inhand.env import YumiInHandEnv

FloatArray = npt.NDArray[np.float64]
#: A gripper (the YuMi's arms).
Side = Literal["left", "right"]


class CandidatesLike(Protocol):
    """The env's grasp candidates (as :class:`dmg_gym.envs.common.candidates.GraspCandidates`)."""

    @property
    def poses_in_object(self) -> FloatArray:
        """(C, 4, 4) gripper poses ``T_O_G``."""
        ...

    @property
    def states(self) -> npt.NDArray[np.int64]:
        """(C, 4) DMG states (pair, node, secondary node, bin)."""
        ...

    @property
    def fingertips_only(self) -> npt.NDArray[np.bool_]:
        """(C,) whether the grasp touches the object with its fingertips only."""
        ...

    @property
    def n_task(self) -> int | None:
        """The first ``n_task`` candidates are task grasps, the rest handover-only."""
        ...

    @property
    def handover_only(self) -> npt.NDArray[np.bool_]:
        """(C,) candidates only the second gripper takes, during a handover."""
        ...

    def grasps6(self) -> FloatArray:
        """(C, 6) principal contact (m) and finger direction of every grasp, object frame."""
        ...


class EnvObjectLike(Protocol):
    """The env's object (as :class:`dmg_gym.envs.common.object_cache.EnvObject`)."""

    @property
    def name(self) -> str:
        """Built-in name or mesh file stem (names the DMG cache file)."""
        ...

    @property
    def mesh(self) -> trimesh.Trimesh:
        """Watertight mesh in metres, object frame."""
        ...

    @property
    def graph(self) -> DexterousManipulationGraph:
        """Its DMG."""
        ...

    @property
    def ctx(self) -> PlannerContext:
        """Planner context of the DMG."""
        ...


class ExecutorLike(Protocol):
    """The env's executor (as :class:`~dmg_gym.envs.inhand.primitives.PrimitiveExecutor`)."""

    def flip_after(self, kind: int, value: FloatArray) -> bool:
        """The holder's wrist flip state after a translation (0) or rotation (1) action."""
        ...

    def grasp_pose(self, side: Side) -> FloatArray:
        """Current TCP pose of ``side`` in the object frame ``T_O_G`` (4x4)."""
        ...


class InHandEnvLike(Protocol):
    """What the expert uses of the (unwrapped) in-hand env: state read, queries asked.

    Every query answers from the current state without simulating; inside
    ``with env.grasp_assumed(grasp):`` they answer for another grasp of the holding
    gripper (the state is restored on exit).
    """

    @property
    def first(self) -> Side:
        """The holding gripper."""
        ...

    @property
    def candidates(self) -> CandidatesLike:
        """The env's grasp candidates (second grasps and landings of regrasps)."""
        ...

    @property
    def env_object(self) -> EnvObjectLike:
        """The object: mesh, DMG, planner context."""
        ...

    @property
    def executor(self) -> ExecutorLike:
        """The primitive executor (the holder's flip state and grasp pose)."""
        ...

    def translation_feasible(self, t_in_tcp: npt.ArrayLike) -> bool:
        """Whether a translation action (holder TCP frame, m) is executable from here."""
        ...

    def rotation_feasible(self, rotation_rad: float) -> bool:
        """Whether a rotation action (rad) is executable from here."""
        ...

    def regrasp_feasible(self, regrasp: npt.ArrayLike) -> bool:
        """Whether a regrasp action (16 values, or 12 without ``S2``) is executable."""
        ...

    def grasp_approachable(self, grasp: npt.ArrayLike) -> bool:
        """Whether a gripper can come in to a (6,) grasp (contact m, finger direction)."""
        ...

    def takeable_candidates(self, slack: float = ...) -> npt.NDArray[np.bool_]:
        """(C,) candidates the second gripper might take from here (a first test)."""
        ...

    def grasp_assumed(
        self, grasp: npt.ArrayLike, flipped: bool | None = ...
    ) -> AbstractContextManager[bool]:
        """Ask the queries as if the holder held the object at the (6,) ``grasp``."""
        ...

    def observation_now(self) -> dict[str, FloatArray]:
        """The observation dict of the current (or assumed) state."""
        ...

    def observation_vector(self) -> FloatArray:
        """(17,) the ``observation`` entry of the current (or assumed) state."""
        ...


if TYPE_CHECKING:

    def _yumi_inhand_is_inhand_env_like(env: YumiInHandEnv) -> InHandEnvLike:
        """Static check (mypy) that ``YumiInHand-v0`` provides what the expert uses."""
        return env
