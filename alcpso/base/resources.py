"""Files the package ships beside its code: the embedded environment, the paper's tables, the task
files and the notebooks.

They are read through ``importlib.resources``, so an installed wheel finds them exactly as a checkout
does. In a checkout, ``alcpso/environment.toml``, ``alcpso/data`` and ``alcpso/notebooks`` are links to
the top-level file and folders; building a wheel copies what they point to into the package.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def path(*parts: str) -> Path:
    """A shipped file or folder as a file-system path (pip installs wheels unpacked, never zipped)."""
    return Path(str(files("alcpso").joinpath(*parts)))


def data(*parts: str) -> Path:
    """A file or folder under the shipped ``data/`` (the paper's tables, task files, robots)."""
    return path("data", *parts)


def notebooks() -> Path:
    """The folder of the suite's source notebooks."""
    return path("notebooks")


def default_environment() -> Path:
    """The embedded default environment (the repository's ``environment.toml``)."""
    return path("environment.toml")
