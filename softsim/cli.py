"""The ``softsim`` command line.

Each sub-command lives in its own module that defines ``register(subparsers)`` (adds its parser
and sets ``func``): the core's (``mesh``, ``run``) in :mod:`softsim.commands`, the applications'
(``collect``, ``train``, ``evaluate``, ``experiment``) in :mod:`softsim.apps.commands`. Errors that softsim raises on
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
    for module in _command_modules():
        module.register(sub)
    return parser


def _command_modules():
    """The sub-command modules of the core and of the applications, sorted by command name."""
    from . import commands
    from .apps import commands as app_commands
    found = {}
    for package in (commands, app_commands):
        for info in pkgutil.iter_modules(package.__path__):
            if info.name.startswith("_"):
                continue
            if info.name in found:
                raise RuntimeError(f"sub-command {info.name!r} is defined twice "
                                   f"({found[info.name]} and {package.__name__}.{info.name})")
            found[info.name] = f"{package.__name__}.{info.name}"
    return [importlib.import_module(found[name]) for name in sorted(found)]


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
