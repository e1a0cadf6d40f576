"""Domain exceptions of dmg-gym: each names the problem and the fix."""

from __future__ import annotations


class DmgError(Exception):
    """Base class of every error dmg-gym raises on purpose.

    The message always says what is wrong and what to do about it. The CLI turns any
    ``DmgError`` into one ``error:`` line on stderr and exit code 2.
    """


class InvalidParameterError(DmgError, ValueError):
    """A parameter is out of its valid range (e.g. a negative resolution)."""


class MeshError(DmgError, ValueError):
    """A mesh cannot be used as an object (empty, NaN vertices, not a mesh, too large...)."""


class UnknownObjectError(DmgError, ValueError):
    """An object name is neither a built-in object nor an existing mesh or graph file."""


class GraphFileError(DmgError, ValueError):
    """A graph file is corrupt, of another format version, or not a dmg-gym graph."""


class PlanningError(DmgError, ValueError):
    """A planning query is malformed (e.g. a point off the object, an angle out of range)."""


class TaskSamplingError(DmgError, RuntimeError):
    """An environment could not sample a feasible task for its object and task options."""


class DatasetExistsError(DmgError, FileExistsError):
    """A dataset with the requested id exists already and would be overwritten."""


class MissingDependencyError(DmgError, ImportError):
    """An optional dependency is needed for this feature; the message says what to install."""


class UnholdableObjectError(InvalidParameterError):
    """The gripper cannot hold an object (too big, too thin, no pair of faces to close on).

    An :class:`InvalidParameterError` (the env's ``object``), so code that caught the envs'
    earlier refusals of such objects still does.
    """
