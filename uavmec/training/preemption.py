"""Preemption and time-limit signals, handled between iterations instead of inside them.

On SLURM, submitit installs a handler for the time-limit warning (``USR2``, what
``sbatch --signal=USR2@<s>`` sends before the limit; ``USR1`` on some setups) that
pickles the call, runs ``scontrol requeue`` and exits with ``SystemExit``. Called
asynchronously, that handler is a race with the training:

* its ``SystemExit`` is raised wherever the main thread happens to be; inside library
  code (a tensordict's ``__bool__``, a ``try/except Exception``) it can be turned into
  another error, so the job "fails", writes a failed result and the sweep reads that
  while the requeued job is still running;
* ``scontrol requeue`` makes SLURM send ``SIGTERM`` to the job, the ``scontrol`` process
  included, so the requeue call itself can die with -15 and raise in the handler.

:class:`DeferredSignals` records such a signal while the loop runs and hands it to the
original handler only at a safe point (after the iteration's checkpoint), from the main
thread; the handler's ``scontrol`` runs with ``SIGTERM`` ignored
(:func:`run_ignoring_sigterm`). A signal after the last iteration is dropped: the run
ends sooner than the time limit. Without a Python-level handler (a plain local run) it
changes nothing: the signal keeps its default action.
"""

from __future__ import annotations

import signal
import subprocess
import threading
import types
from typing import Any, Callable, Sequence

__all__ = ["DeferredSignals", "run_ignoring_sigterm", "DEFERRED"]

DEFERRED: tuple[signal.Signals, ...] = (signal.SIGUSR1, signal.SIGUSR2)
"""The signals a scheduler sends to ask a job to checkpoint and stop (time limit, preemption)."""


def _ignore_sigterm() -> None:  # runs in the child between fork and exec
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def run_ignoring_sigterm(cmd: Sequence[str], timeout: float = 60.0) -> None:
    """Run ``cmd`` to completion with ``SIGTERM`` ignored in it (raises on a non-zero exit).

    For ``scontrol requeue <job>`` from inside the job: SLURM answers the requeue by
    sending ``SIGTERM`` to every process of the job, and a ``scontrol`` killed by it
    reports a failure even though the requeue happened.
    """
    subprocess.run(list(cmd), check=True, timeout=timeout, preexec_fn=_ignore_sigterm)


def _robust_requeue(handler: Callable[..., Any]) -> None:
    """Make a submitit handler's ``scontrol requeue`` survive SLURM's ``SIGTERM``.

    submitit's ``SlurmJobEnvironment._requeue`` runs ``scontrol requeue <job id>``; the
    handler is a bound method of its ``SignalHandler``, whose ``env`` is that environment.
    Anything else is left as it is.
    """
    try:
        from submitit.slurm.slurm import SlurmJobEnvironment
    except ImportError:  # no submitit (the `cluster` extra): not its handler
        return
    env = getattr(getattr(handler, "__self__", None), "env", None)
    if not isinstance(env, SlurmJobEnvironment):
        return

    def requeue(countdown: int) -> None:
        from submitit.core.logger import get_logger

        run_ignoring_sigterm(["scontrol", "requeue", str(env.job_id)])
        get_logger().info(f"Requeued job {env.job_id} ({countdown} remaining timeouts)")

    env._requeue = requeue


class DeferredSignals:
    """Context manager: ``DEFERRED`` signals that have a Python handler wait for :meth:`deliver`.

    ``with DeferredSignals() as signals: ... if signals.pending: <checkpoint>;
    signals.deliver()``. :meth:`deliver` restores the original handlers and calls the
    one of the first signal received, from the caller's frame (submitit's requeues the
    job and raises ``SystemExit``, which then leaves the loop cleanly). Leaving the
    block restores the handlers and drops a signal still pending: it came after the
    last safe point, when only the end of the run (final evaluation, record) is left,
    which is shorter than SLURM's warning (``signal_delay_s``, 120 s by default).
    """

    def __init__(self, signums: Sequence[int] = DEFERRED) -> None:
        self.signums = tuple(signums)
        self._original: dict[int, Any] = {}
        self.received: list[int] = []

    @property
    def pending(self) -> int | None:
        """The first deferred signal received and not yet delivered, else ``None``."""
        return self.received[0] if self.received else None

    def _record(self, signum: int, frame: types.FrameType | None) -> None:
        self.received.append(signum)

    def __enter__(self) -> "DeferredSignals":
        if threading.current_thread() is not threading.main_thread():
            return self  # only the main thread may set handlers (and receives the signals)
        for signum in self.signums:
            handler = signal.getsignal(signum)
            if callable(handler):  # a Python handler (submitit's); defaults stay as they are
                self._original[signum] = handler
                signal.signal(signum, self._record)
        return self

    def restore(self) -> None:
        """Put the original handlers back (idempotent)."""
        for signum, handler in self._original.items():
            signal.signal(signum, handler)
        self._original.clear()

    def deliver(self) -> None:
        """Restore the handlers, then call the original handler of the pending signal."""
        handlers = dict(self._original)
        self.restore()
        if not self.received:
            return
        signum = self.received[0]
        self.received.clear()
        handler = handlers.get(signum)
        if handler is not None:
            _robust_requeue(handler)
            handler(signum, None)

    def __exit__(self, exc_type, exc, tb) -> None:
        if self.received and exc_type is None:
            names = ", ".join(signal.Signals(s).name for s in self.received)
            print(f"preemption: {names} after the last iteration; the run finishes instead")
        self.received.clear()
        self.restore()
