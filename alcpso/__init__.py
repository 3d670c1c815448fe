"""Time-jerk optimal trajectory planning with augmented-Lagrange constrained PSO (Lu et al., 2017).

Data flows one way: environment -> robot & path -> plan points -> problem -> solver -> trajectory.
"""

from .environment import load
from .errors import AlcpsoError, InputError, NotebookFailed
from .problem import Evaluation, TimeJerkProblem
from .schema import Environment
from .trajectory import Trajectory

__version__ = "0.1.0"

__all__ = ["AlcpsoError", "Environment", "Evaluation", "InputError", "NotebookFailed", "TimeJerkProblem",
           "Trajectory", "load", "__version__"]
