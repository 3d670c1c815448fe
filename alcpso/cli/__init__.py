"""Command line: ``alcpso ik | evaluate | solve | retime | pareto | reproduce | study``.

One module per command, each with ``add_parser(sub)`` and ``run(args) -> int``. Command code lives
here, not in the library: the library raises :class:`~alcpso.base.errors.InputError` naming the parameter
it was given (a check takes the name to report, and the commands pass their flags), and this layer
turns it into one line on stderr and exit 2.
"""

from __future__ import annotations

import errno
import sys

from ..base.errors import Infeasible, InputError
from . import evaluate, ik, pareto, reproduce, retime, solve, study
from .common import EXIT_INFEASIBLE, EXIT_INPUT, EXIT_INTERRUPTED, EXIT_OK, Parser, show_progress

COMMANDS = (ik, evaluate, solve, retime, pareto, reproduce, study)

__all__ = ["EXIT_INFEASIBLE", "EXIT_INPUT", "EXIT_INTERRUPTED", "EXIT_OK", "build_parser", "main"]


def build_parser() -> Parser:
    """The ``alcpso`` parser, one subparser per module of :data:`COMMANDS`."""
    parser = Parser(prog="alcpso", description="Time-jerk optimal trajectory planning (Lu et al., 2017).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command; its exit code (0 ok, 2 bad input, 3 infeasible, 130 interrupted)."""
    args = None
    show_progress()
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except InputError as e:
        print(f"alcpso: error: {e}", file=sys.stderr)
        return EXIT_INPUT
    except Infeasible as e:              # known before any solve: no timing meets the limits
        print(f"alcpso: {e}", file=sys.stderr)
        return EXIT_INFEASIBLE
    except BrokenPipeError:
        return EXIT_OK
    except KeyboardInterrupt:
        print("alcpso: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except MemoryError:
        print(f"alcpso: error: {getattr(args, 'command', None) or 'the command'} ran out of memory "
              "(smaller inputs would fit: fewer plan points, particles, runs or samples)", file=sys.stderr)
        return EXIT_INPUT
    except OSError as e:                 # the file system refused a read or write that the checks allowed
        # No room and no file name: standard output (a file's write error names its option, InputError).
        if e.filename is None and e.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
            print(f"alcpso: error: standard output: cannot be written ({e.strerror})", file=sys.stderr)
            return EXIT_INPUT
        where = f": {e.filename}" if e.filename else ""
        print(f"alcpso: error: {e.strerror or e}{where}", file=sys.stderr)
        return EXIT_INPUT
