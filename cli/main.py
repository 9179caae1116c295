"""Entry point of the ``optnano`` command.

Each command lives in its own module under ``cli/`` with ``register(subparsers)`` and
``run(args) -> int``.  Domain errors become one plain sentence on stderr and the contract's exit
status: 2 for invalid input (:class:`optnano.InputError`), 3 for a valid problem that cannot be
solved (:class:`optnano.SolveError`).
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
import traceback
from typing import Any, Sequence

__all__ = ["main", "build_parser", "COMMANDS"]

#: command name -> module under ``optnano_cli``
COMMANDS: dict[str, str] = {
    "identify": "identify",
    "frf": "frf",
    "tune": "tune",
    "export": "export",
    "trajectory": "trajectory",
    "run": "run",
    "plant": "plant",
    "report": "report",
    "mpc": "mpc",
    "simulate": "simulate",
    "sweep": "sweep",
}

EXIT_OK, EXIT_USAGE, EXIT_UNSOLVED, EXIT_INTERRUPTED = 0, 2, 3, 130
#: stdout closed by the reader (128 + SIGPIPE, what a shell reports for a tool killed by it)
EXIT_BROKEN_PIPE = 141

#: what a negative number looks like on the command line, exponents included (argparse's own
#: matcher misses ``-1e-4`` and then reads it as an option: "--ts: expected one argument")
NEGATIVE_NUMBER = re.compile(r"^-\d+$|^-\d*\.\d+$|^-\d+(\.\d*)?[eE][-+]?\d+$|"
                             r"^-\d*\.\d+[eE][-+]?\d+$|^-(inf|infinity|nan)$", re.IGNORECASE)


def _available() -> dict[str, Any]:
    mods: dict[str, Any] = {}
    for name, mod in COMMANDS.items():
        try:
            mods[name] = importlib.import_module(f"optnano_cli.{mod}")
        except ModuleNotFoundError as exc:
            if exc.name != f"optnano_cli.{mod}":
                raise
    return mods


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser, one sub-parser per command."""
    from optnano.version import __version__

    parser = argparse.ArgumentParser(
        prog="optnano",
        description="Design the control of flexure-based nanopositioners: identify plant models "
        "from frequency-response data, tune controllers under margin constraints, generate "
        "trajectories and export gains for real-time controllers.",
        epilog="example:\n  optnano run --out result/      # the whole pipeline on the bundled default problem\n"
        "  optnano COMMAND --help         # the options of one command",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"optnano {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, mod in _available().items():
        mod.register(sub)  # type: ignore[attr-defined]
    _accept_negative_numbers(parser)
    return parser


def _accept_negative_numbers(parser: argparse.ArgumentParser) -> None:
    """Let every (sub)parser read ``--ts -1e-4`` as a value, so the value check answers."""
    parser._negative_number_matcher = NEGATIVE_NUMBER  # type: ignore[attr-defined]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in set(action.choices.values()):
                _accept_negative_numbers(child)


def _command_parser(parser: argparse.ArgumentParser, command: str | None) -> argparse.ArgumentParser:
    """The sub-parser of ``command`` (the top-level parser without one)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and command in action.choices:
            return action.choices[command]  # type: ignore[no-any-return]
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    Ctrl-C is exit 130 with one line on stderr wherever it comes, optnano's imports (about a
    second, before any command runs) included: this module imports nothing of optnano at its
    top, so that the console script reaches this handler first."""
    try:
        _import_with_ctrl_c_deferred()
        return _main(argv)
    except KeyboardInterrupt:
        sys.stderr.write("optnano: interrupted; no output written.\n")
        _end_now_if_steps_still_run()
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # stdout closed early (`optnano ... | head`): quiet, as a shell tool
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so that the interpreter's final flush is quiet
        return EXIT_BROKEN_PIPE


def _import_with_ctrl_c_deferred() -> None:
    """Import numpy and every command's module with a Ctrl-C held until they are loaded, then
    raise it: a KeyboardInterrupt inside a compiled module's initialisation can come out as an
    ImportError with a traceback (numpy: "PyCapsule_Import could not import module datetime"),
    so the interrupt is taken between imports, never inside one."""
    import signal
    import threading

    previous = signal.getsignal(signal.SIGINT)
    if (previous is not signal.default_int_handler
            or threading.current_thread() is not threading.main_thread()):
        return
    pressed: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, frame: pressed.append(signum))
    try:
        import numpy  # noqa: F401  (the heaviest compiled import, and the first)

        build_parser()
    finally:
        signal.signal(signal.SIGINT, previous)
    if pressed:
        raise KeyboardInterrupt


def _end_now_if_steps_still_run() -> None:
    """After a Ctrl-C, end the process at once (exit 130) when steps of ``optnano run`` are
    still running on its threads: the run has removed its staging folder, and the interpreter
    would otherwise wait at exit for those steps to end (threads cannot be stopped)."""
    import os
    import threading

    executor = sys.modules.get("optnano.run.executor")  # not imported: no run, no threads
    prefix = getattr(executor, "THREAD_PREFIX", None)
    if prefix and any(t.name.startswith(prefix) and t.is_alive() for t in threading.enumerate()):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(EXIT_INTERRUPTED)


def _main(argv: Sequence[str] | None) -> int:
    from optnano.errors import InputError, OptnanoError
    from optnano_cli.flags import to_flags

    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # an option the command does not have: its own usage, not the top level's
        _command_parser(parser, getattr(args, "command", None)).error(
            f"unrecognized arguments: {' '.join(extra)}")
    if not getattr(args, "command", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    debug = bool(getattr(args, "debug", False))
    try:
        return int(args.func(args))
    except OptnanoError as exc:  # InputError: exit 2; SolveError and any other: exit 3
        if debug:
            traceback.print_exc()
        # the library names its parameters (`gm_db`); the user typed this command's flags (--gm)
        sys.stderr.write(f"optnano {args.command}: {to_flags(args.command, str(exc))}\n")
        return EXIT_USAGE if isinstance(exc, InputError) else EXIT_UNSOLVED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
