"""Entry point of the ``vinkit`` command: discovers the command modules of ``vinkit.cli``."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

import vinkit.cli
from vinkit.errors import VinkitError


def build_parser() -> argparse.ArgumentParser:
    """Parser with one sub-command per module of ``vinkit.cli`` that has ``register``."""
    parser = argparse.ArgumentParser(
        prog="vinkit",
        description="Visual-inertial navigation toolkit: preintegration, closed-form VI-SfM, "
        "observability, VIO, simulation and evaluation.",
    )
    _threads_option(parser, None)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(vinkit.cli.__path__), key=lambda m: m.name):
        if info.name.startswith("_") or info.name == "main":
            continue
        module = importlib.import_module(f"vinkit.cli.{info.name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(sub)
    for command in sub.choices.values():
        _threads_option(command, argparse.SUPPRESS)  # also after the command: vinkit run --threads 2
    return parser


def _threads_option(parser: argparse.ArgumentParser, default) -> None:
    parser.add_argument(
        "--threads", type=int, default=default, metavar="N",
        help="compute threads per process for BLAS/numba/OpenCV (default 1, or $VINKIT_THREADS; "
        "one thread is fastest for vinkit's small systems, see vinkit.threads)")


def main(argv: list[str] | None = None) -> int:
    """Run ``vinkit``; bad input (:class:`VinkitError`) prints its message and returns 2."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        from vinkit.threads import limit_threads

        limit_threads(args.threads)
        return int(args.func(args) or 0)
    except VinkitError as exc:
        print(f"vinkit {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
