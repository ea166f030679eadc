"""Helper of test_cli_outputs.py: a main thread stuck in C after SIGINT, run as a script."""
import ctypes
import time

from rudder_fd.cli.signals import exit_deadline


def forced() -> int:
    print('forced', flush=True)
    return 130


with exit_deadline(1.0, forced):
    try:
        print('ready', flush=True)      # inside the try: a SIGINT right after it is caught too
        time.sleep(30)
    except KeyboardInterrupt:
        ctypes.CDLL(None).sleep(20)     # a C call that does not return to Python for 20 s
print('not reached')
