"""The package's errors, under one base so that a caller can catch everything alcpso raises on purpose.

``InputError`` is a user's mistake (a file, a key, an argument): the CLI prints it as one line and
exits 2. ``NotebookFailed`` is a notebook of ``alcpso reproduce`` that raised: exit 1, naming it and
the cell. An infeasible solve is not an error: its Result says so (``feasible``, ``message``) and the
CLI exits 3; ``Infeasible`` is a task that no timing can satisfy, known before any solve (exit 3 too).
"""


class AlcpsoError(Exception):
    """Base of every error that alcpso raises on purpose."""


class InputError(AlcpsoError, ValueError):
    """Bad input from a user: a file, a key, an argument. The message names it and says what is wrong."""


class NotebookFailed(AlcpsoError, RuntimeError):
    """A notebook raised; the message names it and the cell, and where its executed copy is."""


class Infeasible(AlcpsoError):
    """A task that no timing can satisfy, known before solving; the message says which limit and where."""
