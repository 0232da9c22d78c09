"""One call run in a forked child process beside the caller's own work: the two feet of a
long recording are detected on two cores. ROS-free.

The child inherits its arguments by ``fork`` (nothing is pickled on the way in) and sends
back the result alone. Whatever goes wrong with the child (it cannot be started, dies, or
raises), :meth:`Beside.result` makes the same call in the caller's process: the answer is
the one a serial run gives, only sooner. ``fork`` is used only where it is safe: on a
platform that has it, from a process with no other Python thread (a ROS node's executor
threads could hold locks the child would need); elsewhere the call runs in the caller.
"""
from __future__ import annotations

import multiprocessing
import os
import threading
from typing import Any, Callable


def _only_thread() -> bool:
    return threading.active_count() == 1


def can_fork() -> bool:
    """Whether a child can be forked safely from here (see the module docstring)."""
    return ('fork' in multiprocessing.get_all_start_methods() and _only_thread()
            and (os.cpu_count() or 1) > 1)


def default_workers() -> int:
    """Processes worth using for one recording's detection: 2 (one per foot) with two or
    more cores, else 1."""
    return 2 if (os.cpu_count() or 1) > 1 else 1


def _child(send, fn, args) -> None:
    try:
        msg = ('ok', fn(*args))
    except BaseException as exc:                 # noqa: BLE001 - told to the parent
        msg = ('error', repr(exc))
    try:
        send.send(msg)
    except (OSError, EOFError):                  # the caller has gone: nobody to tell
        pass
    finally:
        send.close()


class Beside:
    """``fn(*args)``, started in a forked child when :func:`can_fork` (else deferred)."""

    def __init__(self, fn: Callable[..., Any], *args):
        self.fn, self.args = fn, args
        self._proc = self._recv = None
        self.ran_in_child = False
        if not can_fork():
            return
        ctx = multiprocessing.get_context('fork')
        try:
            self._recv, send = ctx.Pipe(duplex=False)
            self._proc = ctx.Process(target=_child, args=(send, fn, args), daemon=True)
            self._proc.start()
            send.close()
        except OSError:                          # no process or pipe to be had: run here
            self._proc = self._recv = None

    def result(self) -> Any:
        """The call's value (from the child, or computed here when the child failed)."""
        if self._proc is None:
            return self.fn(*self.args)
        try:
            status, value = self._recv.recv()
        except (EOFError, OSError):
            status, value = 'died', None
        finally:
            self._recv.close()
            self._proc.join()
        if status == 'ok':
            self.ran_in_child = True
            return value
        return self.fn(*self.args)               # the child failed: the serial answer

    def cancel(self) -> None:
        """Stop the child if its answer will not be asked for (the caller failed)."""
        if self._proc is not None and self._proc.is_alive():
            self._proc.terminate()
            self._proc.join()
        if self._recv is not None:
            self._recv.close()
        self._proc = None
