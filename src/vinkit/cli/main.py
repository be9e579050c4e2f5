"""Entry point of the ``vinkit`` command: discovers the command modules of ``vinkit.cli``."""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import re
import sys
import tempfile
from pathlib import Path

import vinkit.cli
from vinkit.errors import VinkitError


def build_parser() -> argparse.ArgumentParser:
    """Parser with one sub-command per module of ``vinkit.cli`` that has ``register``."""
    parser = argparse.ArgumentParser(
        prog="vinkit",
        description="Visual-inertial navigation toolkit: preintegration, closed-form VI-SfM, "
        "observability, VIO, simulation and evaluation.",
    )
    from vinkit import __version__

    parser.add_argument("--version", action="version", version=f"vinkit {__version__}")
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


#: Options that name an output file, and the (command, option) pairs that name an output folder.
_FILE_OUTPUTS = ("out", "plot", "timing", "rerun", "landmarks_out", "calib_out", "calib_plot")
#: (command, option) pairs that name an output file of that command only (an input elsewhere).
_COMMAND_FILE_OUTPUTS = {("run", "covariance")}
_DIR_OUTPUTS = {("simulate", "out"), ("demo", "out_dir"), ("track", "png"), ("render", "out")}
#: Options that name a folder for some inputs only: (command, option) -> test on the arguments.
_DIR_OUTPUTS_IF = {("convert", "out"): lambda args: _is_bag(args.source)}  # a bag converts into a folder


def _is_bag(path: str) -> bool:
    from vinkit.datasets.rosbag import is_bag

    return is_bag(path)


def _prepare_outputs(args: argparse.Namespace) -> None:
    """Check every output path before any work starts (a file where a folder is expected or the
    other way round, a place that cannot be written) and create the missing folders."""
    names = ({(args.command, a) for a in _FILE_OUTPUTS}
             | {d for d in _DIR_OUTPUTS | _COMMAND_FILE_OUTPUTS if d[0] == args.command})
    for command, attr in sorted(names):
        value = getattr(args, attr, None)
        if not value:
            continue
        option = "--" + attr.replace("_", "-")
        path = Path(value)
        test = _DIR_OUTPUTS_IF.get((command, attr))
        folder = (command, attr) in _DIR_OUTPUTS or (test is not None and test(args))
        if folder and path.exists() and not path.is_dir():
            raise VinkitError(f"{option} {value}: names a file, a folder is expected")
        if not folder and path.is_dir():
            raise VinkitError(f"{option} {value}: names a folder, a file is expected")
        target = path if folder else path.parent
        blocking = next((a for a in (target, *target.parents) if a.exists() and not a.is_dir()), None)
        if blocking is not None:
            raise VinkitError(f"{option} {value}: {blocking} is a file, not a folder")
        try:
            target.mkdir(parents=True, exist_ok=True)
            # Permission bits do not tell (root ignores them, /proc refuses anyway): try it.
            with tempfile.TemporaryFile(dir=target):
                pass
        except OSError as exc:
            raise VinkitError(f"{option} {value}: cannot write in {target} ({exc.strerror})") from None


_NEGATIVE = re.compile(r"^-(\d|\.\d)")


def _join_negative_values(parser: argparse.ArgumentParser, argv: list[str]) -> list[str]:
    """``--bg -0.002,0.01,0.03`` as users type it: argparse takes a value that starts with ``-``
    for an option, so join it to its option (``--bg=-0.002,...``) when that option takes one."""
    sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
    command = next((t for t in argv if sub is not None and t in sub.choices), None)
    actions = dict(parser._option_string_actions)
    if command is not None:
        actions |= sub.choices[command]._option_string_actions
    out: list[str] = []
    i = 0
    while i < len(argv):
        token = argv[i]
        action = actions.get(token)
        takes_value = action is not None and action.nargs is None and not isinstance(
            action, argparse._StoreConstAction | argparse._StoreTrueAction | argparse._StoreFalseAction)
        if takes_value and i + 1 < len(argv) and _NEGATIVE.match(argv[i + 1]):
            out.append(f"{token}={argv[i + 1]}")
            i += 2
            continue
        out.append(token)
        i += 1
    return out


def main(argv: list[str] | None = None) -> int:
    """Run ``vinkit``; bad input (:class:`VinkitError`) prints its message and returns 2."""
    parser = build_parser()
    argv = _join_negative_values(parser, list(sys.argv[1:] if argv is None else argv))
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        from vinkit.threads import limit_threads

        limit_threads(args.threads)
        _prepare_outputs(args)
        return int(args.func(args) or 0)
    except VinkitError as exc:
        print(f"vinkit {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of our output went away (``vinkit ... | head``): not an error of ours. Point
        # stdout at /dev/null so that the interpreter's final flush does not raise again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
