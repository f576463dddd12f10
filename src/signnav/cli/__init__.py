"""The ``signnav`` command: one subcommand per job, each parsing its flags and calling one library function.

A user's mistake (a bad file, flag or folder) prints one line, ``signnav: error: ...``, and exits 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "run"):
        parser.print_help()
        return 2
    import warnings

    from signnav.errors import SignnavError

    warnings.showwarning = _one_line_warning
    stopped: list[int] = []
    previous = _stop_on_sigterm(stopped)
    try:
        return int(args.run(args) or 0)
    except SignnavError as exc:
        print(f"signnav: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        what = "stopped (SIGTERM)" if stopped else "interrupted"
        print(f"signnav: {what}; run the same command again to resume", file=sys.stderr)
        return 143 if stopped else 130
    finally:
        if previous is not None:
            import signal

            signal.signal(signal.SIGTERM, previous)


def _stop_on_sigterm(stopped: list[int]):
    """Make SIGTERM (what a cluster's scheduler or ``kill`` sends before it kills) stop the command as
    Ctrl-C does: the worker pools are shut down and the one-line message says how to resume, instead of the
    process vanishing. Checkpoints and outputs are written to a temporary file and renamed, so stopping
    anywhere leaves nothing half-written. Returns the handler it replaced (None outside the main thread)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None

    def stop(signum, frame) -> None:
        stopped.append(signum)
        raise KeyboardInterrupt

    return signal.signal(signal.SIGTERM, stop)


def _parser() -> argparse.ArgumentParser:
    from signnav.agents import AGENTS
    from signnav.cli.learning import add_learning_commands
    from signnav.cli.runs import add_run_commands
    from signnav.cli.world import add_world_commands

    parser = argparse.ArgumentParser(
        prog="signnav", description="Signage-driven robot navigation in large buildings."
    )
    parser.add_argument("--version", action="version", version=_version())
    commands = parser.add_subparsers(title="commands")
    add_world_commands(commands)
    bench = commands.add_parser("bench", help="speed benchmarks").add_subparsers(title="bench commands")
    add_run_commands(commands, bench, AGENTS)
    add_learning_commands(commands, bench)
    return parser


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"signnav: warning: {message}", file=sys.stderr)


def _version() -> str:
    from signnav import __version__

    return f"signnav {__version__}"
