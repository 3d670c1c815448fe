"""A notebook's progress bar, moved by the library's progress lines (``base.progress``)."""

from __future__ import annotations

import re

_COUNT = re.compile(r"\b(\d+)/(\d+)\b")      # "study [3/30] ...", "pareto  5/12 solves ...": done of total


class Bar:
    """A ``tqdm.auto`` bar (a widget in JupyterLab, text elsewhere) to pass as ``progress=``.

    A line that says ``done/total`` moves the bar there; every line shows beside the bar, so a run
    without counts still shows what it is doing. A bar that reaches its total closes, and the next
    counted line starts a new one (a notebook that runs several studies gets one bar each).
    """

    def __init__(self, desc: str):
        self.desc = desc
        self._bar = None

    def __call__(self, line: str) -> None:
        from tqdm.auto import tqdm

        if self._bar is None:
            self._bar = tqdm(total=None, desc=self.desc, leave=True)
        m = _COUNT.search(line)
        if m:
            done, total = int(m.group(1)), int(m.group(2))
            self._bar.total = total
            self._bar.n = min(done, total)
        self._bar.set_postfix_str(line.strip()[-100:], refresh=True)
        if m and done >= total:
            self.close()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def bar(desc: str) -> Bar:
    """A progress callback for a notebook cell: ``study.study(..., progress=report.progress.bar("runs"))``."""
    return Bar(desc)
