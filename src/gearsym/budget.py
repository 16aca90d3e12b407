"""A time budget on the symbolic work of one command (issue 19 item 5).

The expression limits (:mod:`gearsym.symbolic.expr`: 40 digits, degree 16, 256 terms) bound
what a file may write, not what the derivation makes of it: a dbt whose P2 ratio is
``(beta1+beta2+I_m+I_s)`` multiplied by itself four times has degree 4, yet the reduced
model's rational functions in six symbols keep SymPy's multivariate GCDs busy for hours.
Their cost has no useful bound from the input's size, so the symbolic commands (``ratios``,
``coeffs``, ``equations``, ``derive``) run under a wall-clock budget,
:data:`SYMBOLIC_BUDGET_S` (``GEARSYM_SYMBOLIC_BUDGET_S`` to change it): past it they stop with
exit status 2 and one sentence naming the budget, never run for minutes. The built-in
topologies take a few seconds at most.

The budget is a SIGALRM timer, so it applies in the main thread of a platform with
``signal.setitimer``; a caller's own, earlier timer (a test's guard) is kept: the budget
never postpones it. The timer never interrupts an import (it waits for it to finish), so the
process stays usable after a spent budget (the Python API, a test run).
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

from .errors import GearsymError

#: Seconds of symbolic work one command may take.
SYMBOLIC_BUDGET_S = 60.0


class _Spent(BaseException):
    """Raised by the timer; a BaseException, so no ``except Exception`` inside SymPy keeps
    it from ending the work."""


def budget_s() -> float:
    """The budget in seconds: ``GEARSYM_SYMBOLIC_BUDGET_S`` if set (a positive number), else
    :data:`SYMBOLIC_BUDGET_S`."""
    text = os.environ.get("GEARSYM_SYMBOLIC_BUDGET_S", "")
    if not text:
        return SYMBOLIC_BUDGET_S
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0 < value < 1e6:
        raise GearsymError(f"GEARSYM_SYMBOLIC_BUDGET_S={text!r}: expected a number of seconds "
                           "above 0 (and below 1e6).")
    return value


@contextmanager
def symbolic_budget(what: str) -> Iterator[None]:
    """Run the block within :func:`budget_s` seconds, else raise GearsymError naming
    ``what`` and the budget."""
    seconds = budget_s()
    if (threading.current_thread() is not threading.main_thread()
            or not hasattr(signal, "setitimer")):
        yield
        return
    outer_delay, _ = signal.getitimer(signal.ITIMER_REAL)
    if 0 < outer_delay <= seconds:  # a caller's timer fires first: leave it alone
        yield
        return

    def spent(signum, frame):
        # never inside an import: a module left half-imported breaks every later use of it
        # in this process (the API, a test run); try again a moment later
        f = frame
        while f is not None:
            if "importlib" in f.f_code.co_filename:
                signal.setitimer(signal.ITIMER_REAL, 0.05)
                return
            f = f.f_back
        raise _Spent

    start = time.monotonic()
    previous = signal.signal(signal.SIGALRM, spent)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    except _Spent:
        raise GearsymError(
            f"{what}: the symbolic derivation took more than its budget of {seconds:g} s "
            "(a closed form of very high degree: the ratios or --subs make the reduced "
            "model's rational functions too large to cancel); write the ratios as simpler "
            "expressions, or set GEARSYM_SYMBOLIC_BUDGET_S to allow more.") from None
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        if outer_delay > 0:  # the caller's timer, less the time spent here
            signal.setitimer(signal.ITIMER_REAL,
                             max(outer_delay - (time.monotonic() - start), 1e-3))
