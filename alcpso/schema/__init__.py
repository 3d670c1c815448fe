"""The typed sections of an environment: what a validated ``environment.toml`` holds.

``alcpso.schema.task`` holds the task sections and the bounds of every number,
``alcpso.schema.settings`` the solver settings; both are importable from here.

Plain frozen dataclasses, importing nothing of this package, so that the models (robot, paths) and
the solvers can name their settings without the TOML reading (``alcpso.task.environment``) above them.
A field's rule for the reader (sign, least whole number, choices, a bound with its reason) is declared
with the field in ``metadata``:

- ``sign``: ``"positive"`` (the default for a number), ``"nonnegative"`` (the default for a list of
  numbers) or ``None``;
- ``minimum``: the least value of a whole number (default 1);
- ``empty``: a list may be empty (default: it may not);
- ``choices``: the strings allowed (``said``: how the message lists them, default "one of a, b");
- ``rule``: ``(test, message)``, a further test of the value and the message when it fails
  (``{value}`` in it is the value read).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from .settings import (
    EDGES,
    GRADIENTS,
    IK_TASKS,
    INITS,
    ALCPSOSettings,
    IKSettings,
    PenaltySettings,
    RecommendedSettings,
    Seeds,
    SQPSettings,
)
from .task import (
    DEFAULT_MAX_PLAN_POINTS,
    MAX_COUNT,
    MAX_MAGNITUDE,
    MAX_PLAN_POINTS,
    MIN_H,
    MIN_TOTAL_TIME,
    Limits,
    Objective,
    Path,
    Robot,
    Segments,
    Waypoints,
)

__all__ = ["ALCPSOSettings", "EDGES", "Environment", "GRADIENTS", "IKSettings", "IK_TASKS", "INITS", "Limits",
           "DEFAULT_MAX_PLAN_POINTS", "MAX_PLAN_POINTS", "MAX_COUNT", "MAX_MAGNITUDE", "MIN_H", "MIN_TOTAL_TIME",
           "Objective", "Path", "PenaltySettings",
           "RecommendedSettings", "Robot", "SQPSettings", "Seeds", "Segments", "Waypoints", "describe"]


def describe(file: str | None, overrides: str, label: str) -> str:
    """What messages call an environment (``Environment.source``): the file, or the label of one built
    in memory, and the overrides merged over it, if any."""
    name = file if file is not None else label
    return f"{name} (overrides: {overrides})" if overrides else name


@dataclass(frozen=True)
class Environment:
    """A validated experiment environment: the task sections, the settings, and where it came from.

    Attributes
    ----------
    waypoints : Waypoints
    limits : Limits
    objective : Objective
    robot : Robot or None
        None for a joint-space task (plan points given as a table).
    path : Path or Segments or None
        The ``[path]`` section (not a file path; see ``file``).
    ik : IKSettings
    seeds : Seeds
    alcpso : ALCPSOSettings
    penalty : PenaltySettings
    sqp : SQPSettings
    recommended : RecommendedSettings
    file : str or None
        The TOML file read (None for one built in memory). Not ``path``: that is the [path] section.
    overrides : str
        The overrides merged over the file, as ``alcpso.k_max=20, ...``; empty for none.
    label : str
        What messages call an environment built in memory (``from_dict(..., source=...)``).
    units : str
        The task file's units: ``"deg_mm"``, or ``"si"`` (converted when read; ``environment.units``).
    """

    waypoints: Waypoints
    limits: Limits
    objective: Objective
    robot: Robot | None
    path: Path | Segments | None
    ik: IKSettings
    seeds: Seeds
    alcpso: ALCPSOSettings
    penalty: PenaltySettings
    sqp: SQPSettings
    recommended: RecommendedSettings
    file: str | None = None
    overrides: str = ""
    label: str = "<memory>"
    units: str = "deg_mm"

    @property
    def source(self) -> str:
        """What messages call this environment: the file (or label) and the overrides, if any."""
        return describe(self.file, self.overrides, self.label)

    @property
    def joints(self) -> int:
        """The number of joints (rows of the plan points)."""
        if self.waypoints.joints_deg is not None:
            return len(self.waypoints.joints_deg)
        assert self.robot is not None
        return self.robot.joints

    def with_changes(self, **sections: Any) -> Environment:
        """A copy with whole sections replaced (for sweeps: ``env.with_changes(limits=...)``)."""
        return replace(self, **sections)

    def with_plan_points(self, count: int) -> Environment:
        """The task with ``count`` plan points along its path, from the IK (sweeps over the plan points)."""
        if self.path is None:
            raise ValueError(f"{self.source}: plan points along a path need a [path] section")
        return replace(self, path=replace(self.path, plan_points=int(count)), waypoints=Waypoints("ik", None))
