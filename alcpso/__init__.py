"""Time-jerk optimal trajectory planning with augmented-Lagrange constrained PSO (Lu et al., 2017).

Data flows one way: environment -> robot & path -> plan points -> problem -> solver -> trajectory.
"""

import logging

from .base.errors import AlcpsoError, InputError, NotebookFailed
from .models.trajectory import Trajectory
from .schema import Environment
from .solvers import Result, solve
from .task.environment import load
from .task.problem import Evaluation, TimeJerkProblem

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())     # progress lines: quiet until shown

__all__ = ["AlcpsoError", "Environment", "Evaluation", "InputError", "NotebookFailed", "Result", "TimeJerkProblem",
           "Trajectory", "load", "solve", "__version__"]
