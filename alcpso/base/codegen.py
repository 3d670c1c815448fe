"""casadi Functions compiled to C once per machine and kept in a cache folder, with casadi's virtual
machine as the fallback.

Why: the torque rows of the large-scale NLP evaluate RNEA and its Jacobian at every sample of every
interval, every iteration. casadi's virtual machine takes 112 ms for 1800 samples of a UR5 (200
intervals); the same function compiled by gcc -O1 takes 13 ms, after a 2 s compilation. The compiled
library is kept under ``cache_dir()`` by the SHA-256 of its C source, so a robot pays the compilation
once; a machine without a C compiler (or with ``ALCPSO_COMPILE=0``) runs the virtual machine, with the
same values to rounding.
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

log = logging.getLogger(__name__)

COMPILE_TIMEOUT_S = 120.0
FLAGS = ("-O1", "-fPIC", "-shared")


def cache_dir() -> Path:
    """``$ALCPSO_CACHE``, else ``$XDG_CACHE_HOME/alcpso``, else ``~/.cache/alcpso``."""
    if os.environ.get("ALCPSO_CACHE"):
        return Path(os.environ["ALCPSO_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "alcpso"


def compiled(function):
    """``function`` (a casadi Function) compiled to a shared library, or ``function`` itself where that
    cannot be done (no compiler, a read-only cache, ``ALCPSO_COMPILE=0``): a Function either way."""
    import casadi as ca

    compiler = shutil.which(os.environ.get("CC", "gcc"))
    if os.environ.get("ALCPSO_COMPILE", "1") == "0" or compiler is None:
        return function
    name = function.name()
    with tempfile.TemporaryDirectory(prefix="alcpso-codegen-") as tmp:
        source = Path(tmp) / f"{name}.c"
        generator = ca.CodeGenerator(source.name, {"with_header": False})
        generator.add(function)
        generator.generate(str(tmp) + os.sep)
        code = source.read_bytes()
        key = hashlib.sha256(code + " ".join(FLAGS).encode()).hexdigest()[:24]
        target = cache_dir() / f"{name}-{key}.so"
        if not target.is_file():
            try:
                target.parent.mkdir(parents=True, exist_ok=True)
                built = Path(tmp) / target.name
                log.info("compiling %s for this robot (once; kept in %s)", name, target.parent)
                subprocess.run([compiler, *FLAGS, str(source), "-o", str(built)], check=True,
                               capture_output=True, timeout=COMPILE_TIMEOUT_S)
                staged = target.with_name(f".{target.name}.{os.getpid()}.tmp")
                shutil.copyfile(built, staged)
                os.replace(staged, target)            # whole, even with two runs compiling at once
            except (OSError, subprocess.SubprocessError) as e:
                log.info("%s runs in casadi's virtual machine: it could not be compiled (%s)", name, e)
                return function
    try:
        return ca.external(name, str(target))
    except RuntimeError as e:                         # a damaged library: fall back, leave it to the user
        log.info("%s runs in casadi's virtual machine: %s could not be loaded (%s)", name, target, e)
        return function
