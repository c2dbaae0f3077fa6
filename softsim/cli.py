"""The ``softsim`` command line.

Each sub-command lives in its own module of :mod:`softsim.commands` that defines
``register(subparsers)`` (adds its parser and sets ``func``). Errors that softsim raises on
purpose (``SoftsimError``, ``learning.DataError``), invalid options and file-system errors
(``OSError``: a folder that cannot be created, a full disk) print one line and exit with code 2.
"""
import argparse
import importlib
import pkgutil
import sys

from . import __version__
from .errors import SoftsimError


def _expected_errors():
    errors = [SoftsimError]
    try:  # the learning module is optional glue here; the simulator never depends on it
        from learning.errors import DataError
        errors.append(DataError)
    except ImportError:
        pass
    return tuple(errors)


class _Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line on stderr (exit code 2), no usage block."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="softsim", description="Soft-robot FEM simulation and learning.")
    parser.add_argument("--version", action="version", version=f"softsim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    from . import commands
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 1
    try:
        return int(args.func(args) or 0)
    except _expected_errors() as exc:
        print(f"softsim {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"softsim {args.command}: error: out of memory (reduce the problem size)", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"softsim {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"softsim {args.command}: interrupted", file=sys.stderr)
        return 130


def _one_line(exc) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


if __name__ == "__main__":
    sys.exit(main())
