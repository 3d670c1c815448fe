"""A recording shown where a user is: an embedded viewer in a notebook with rerun's notebook extra, else
the command that opens it."""

from __future__ import annotations

import logging
import os
from pathlib import Path


def show(path: str | os.PathLike, *, name: str | None = None, width: int | str = "auto",
         height: int | str = 600):
    """Show a recording inline in a notebook; without rerun's notebook extra, say how to open it.

    With the extra (``pip install "rerun-sdk[notebook]"``, which adds ``rerun-notebook``) and an
    IPython kernel, an embedded viewer is displayed and returned: a ``rerun.notebook.Viewer`` fed by
    a recording stream with the file's recording id into which the file is loaded
    (``log_file_from_path``: data, blueprint and its activation as in the file). ``width`` is in
    pixels or ``"auto"`` (the cell's width). Otherwise one line says how to open the file (under the cell,
    or to the logger outside IPython), naming it
    ``name`` (default: the path; a notebook passes a name relative to its output folder), and None
    is returned.

    Without a frontend (papermill) the data wait in the widget's queue and nothing blocks. The
    browser fetches the viewer's code from app.rerun.io unless ``RERUN_NOTEBOOK_ASSET`` (read when
    rerun-notebook is imported) says otherwise; see rerun-notebook's README.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no recording at {path}")
    try:
        import rerun_notebook  # noqa: F401  (the extra; rerun.notebook.Viewer needs it)
        from IPython import get_ipython
    except ImportError:
        extra, in_kernel = False, False
    else:
        extra, in_kernel = True, getattr(get_ipython(), "kernel", None) is not None   # not terminal IPython
    if in_kernel:
        import rerun as rr
        from rerun.chunk import RrdReader
        from rerun.notebook import Viewer

        [store] = RrdReader(path).recordings()
        rec = rr.RecordingStream(store.application_id, recording_id=store.recording_id, send_properties=False)
        if rr.is_enabled(recording=rec):                  # RERUN=off would show an empty viewer
            viewer = Viewer(width=width, height=height, recording=rec)
            rec.log_file_from_path(path)
            del rec                   # dropping the stream waits until the file's loader has sent it all
            viewer.display()
            return viewer
    name = name or str(path)
    hint = "" if extra else '  (to view recordings inline in a notebook: pip install "rerun-sdk[notebook]")'
    line = f"open {name} with: rerun {name}{hint}"
    try:
        from IPython import get_ipython
        from IPython.display import Markdown, display
    except ImportError:
        get_ipython = None
    if get_ipython is not None and get_ipython() is not None:
        display(Markdown(f"open `{name}` with `rerun {name}`{hint}"))      # a notebook: under the cell
    else:
        logging.getLogger(__name__).info(line)
    return None
