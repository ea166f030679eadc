"""SIGTERM as Ctrl-C: a process manager's stop unwinds the same clean-up as an operator's."""
from __future__ import annotations

import os
import signal
import socket
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While inside, SIGTERM raises KeyboardInterrupt (exit 130, partial outputs removed);
    the previous handler is restored after. Off the main thread it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def exit_deadline(seconds: float, on_timeout: Callable[[], int]) -> Iterator[None]:
    """Exit the process ``seconds`` after a SIGINT / SIGTERM if the block has not ended by then.

    Python runs its signal handlers between bytecodes of the main thread, so a main thread
    stuck in C (a DDS call that does not return) never sees Ctrl-C. The C-level handler still
    writes the signal's number to the wakeup fd (:func:`signal.set_wakeup_fd`); a watchdog
    thread waits on it and, once the deadline has passed with the block still running, calls
    ``on_timeout()`` (print what is known) and ``os._exit`` with its return value. Off the
    main thread it does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    reader, writer = socket.socketpair()
    writer.setblocking(False)
    done = threading.Event()

    def watch() -> None:
        try:
            while not done.is_set():
                got = reader.recv(64)
                if not got:
                    return
                if not {signal.SIGINT, signal.SIGTERM} & set(got):
                    continue
                if done.wait(seconds):
                    return
                code = on_timeout()
                os._exit(code)
        except OSError:
            return

    previous = signal.set_wakeup_fd(writer.fileno(), warn_on_full_buffer=False)
    thread = threading.Thread(target=watch, name='exit-deadline', daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        signal.set_wakeup_fd(previous)
        writer.close()
        reader.close()
