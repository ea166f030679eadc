"""The ``rudder-fd`` command: one entry point, one module per subcommand.

Each subcommand lives in ``rudder_fd/cli/<name>.py`` and exposes

- ``register(subparsers) -> argparse.ArgumentParser``: add its parser (help text with
  examples in an epilog). Keep it cheap: import heavy modules (torch, rclpy) in ``run``.
- ``run(args: argparse.Namespace) -> int``: do the work and return the exit code.

Errors meant for the user are :class:`rudder_fd.errors.RudderFdError`; :func:`main` prints
them as one ``ERROR: ...`` line on stderr and returns 2. Anything else is a bug and keeps
its traceback.
"""
from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from typing import TYPE_CHECKING

from rudder_fd import __version__
from rudder_fd.errors import RudderFdError

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

# Subcommand modules under rudder_fd/cli/, in the order `--help` lists them.
COMMANDS: tuple[str, ...] = ('simulate', 'info', 'vehicle', 'train', 'analyze', 'evaluate',
                            'monitor', 'replay', 'echo')

EXIT_USAGE = 2  # bad arguments or a RudderFdError, as argparse uses for usage errors
EXIT_INTERRUPTED = 130  # 128 + SIGINT
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, as a shell reports a tool killed by it
EXIT_INTERNAL = 1  # an unexpected exception: a bug of ours

DESCRIPTION = """\
rudder_fd watches an AUV's sensor stream and tells which of its four fins (top, bottom,
port, starboard) failed, what kind of fault it is, how serious, and what the vehicle
should do, after the Sailfish-210 SVD-LSTM method. It also simulates missions with
injected fin faults and writes them as rosbag2 bags.
"""

EPILOG = """\
examples:
  rudder-fd simulate --scenario healthy_survey --duration 600 --seed 1 --out bags/healthy
  rudder-fd simulate --scenario healthy_survey --duration 600 --seed 2 \\
      --fault starboard:deflection:-15@300 --out bags/starboard_down_15
  rudder-fd info bags/starboard_down_15
  rudder-fd analyze --bag bags/starboard_down_15 --out results/starboard_down_15
  rudder-fd monitor --use-sim-time -p reorder_window_s:=1.0 &     # the live node
  rudder-fd replay bags/starboard_down_15 --rate 20 & rudder-fd echo
  rudder-fd <command> --help      options and examples of one command
"""


def _quiet_torchscript_warnings() -> None:
    """Hide torch's TorchScript deprecation notices; they are about torch, not the user's data."""
    for category in (DeprecationWarning, FutureWarning, UserWarning):
        warnings.filterwarnings('ignore', message=r'.*TorchScript', category=category)


def build_parser() -> argparse.ArgumentParser:
    """Return the top-level parser with every subcommand of :data:`COMMANDS` registered."""
    parser = argparse.ArgumentParser(
        prog='rudder-fd',
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument('--version', action='version', version=f'%(prog)s {__version__}')
    subparsers = parser.add_subparsers(dest='command', metavar='<command>', title='commands')
    for name in COMMANDS:
        module = importlib.import_module(f'{__name__}.{name}')
        subparser = module.register(subparsers)
        subparser.set_defaults(run=module.run)
    return parser


def _exit_code(exc: SystemExit) -> int:
    """Map argparse's ``SystemExit`` (``--help``, ``--version``, usage errors) to an int."""
    if exc.code is None:
        return 0
    return exc.code if isinstance(exc.code, int) else EXIT_USAGE


TRACEBACK_ENV = 'RUDDER_FD_TRACEBACK'
"""Set (non-empty) to see the traceback of an internal error instead of its one line."""


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``rudder-fd`` with ``argv`` (default ``sys.argv[1:]``) and return the exit code."""
    _quiet_torchscript_warnings()
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args: list[str] = []
    if '--ros-args' in argv:        # ROS arguments go to rclpy untouched
        i = argv.index('--ros-args')
        argv, ros_args = argv[:i], argv[i:]
    try:
        args = parser.parse_args(argv)
        args.ros_args = ros_args
    except SystemExit as exc:
        return _exit_code(exc)
    run: Callable[[argparse.Namespace], int] | None = getattr(args, 'run', None)
    if run is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        return run(args)
    except RudderFdError as exc:
        message = ' '.join(str(exc).split()) or type(exc).__name__
        print(f'ERROR: {message}', file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # the reader went away (`rudder-fd info BAG | head`): stop quietly, as a Unix tool does
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except OSError as exc:
        # a file system that fails under us (full, read-only, gone): one line, never a traceback
        where = f': {exc.filename}' if exc.filename else ''
        print(f'ERROR: {exc.strerror or exc}{where}', file=sys.stderr)
        return EXIT_USAGE
    except Exception as exc:  # noqa: BLE001 -- a bug of ours: one line for the user, the traceback on request
        import os

        if os.environ.get(TRACEBACK_ENV):
            raise
        text = ' '.join(str(exc).split())
        print(f'ERROR: internal error ({type(exc).__name__}{": " + text if text else ""}); a bug in '
              f'rudder_fd: please report it with the command line ({TRACEBACK_ENV}=1 shows the traceback)',
              file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == '__main__':
    sys.exit(main())
