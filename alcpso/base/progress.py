"""Progress of long work, told as lines: to the caller's callback, or else to the module's logger.

The library never prints. A function that runs long takes ``progress`` (a callable of one line); left
out, its lines go to ``logging`` at INFO under the module's name, beneath the ``alcpso`` logger, which
keeps them quiet until an application shows them: the CLI writes them on stderr
(``cli.common.show_progress``), a notebook draws a progress bar (``report.progress.bar``).
"""

from __future__ import annotations

import logging
from collections.abc import Callable

Progress = Callable[[str], None]


def reporter(progress: Progress | None, name: str) -> Progress:
    """Where a function's progress lines go: ``progress`` if given, else the logger ``name`` at INFO."""
    return progress if progress is not None else logging.getLogger(name).info
