"""A wall-clock deadline that stops the compiled kernels from another thread.

The kernels of :mod:`sh_opt.exact._kernel` cannot read a clock (numba has none that can be
cached), so a timer thread sets the ``C_STOP`` counter of every counter array registered with
:meth:`Deadline.arm` when the deadline passes. The kernels' entry points run without the GIL
(``nogil=True``), so the timer runs while they do; they read ``C_STOP`` at every expansion
(search) or evaluated state (policy evaluation) and unwind. A kernel call stopped this way
still returns a certified bound (search) or NaN (evaluation, which the caller discards).
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np

__all__ = ["Deadline"]


class Deadline:
    """Set ``ctr[C_STOP] = 1`` on the armed counter arrays at the wall time ``at``.

    Parameters
    ----------
    at : float or None
        The deadline as a :func:`time.perf_counter` value (``None``: never).

    Examples
    --------
    >>> import numpy as np, time
    >>> ctr = np.zeros(7, dtype=np.int64)
    >>> with Deadline(time.perf_counter() + 0.01) as dl:
    ...     _ = dl.arm(ctr)
    ...     time.sleep(0.2)
    >>> int(ctr[6]), dl.passed
    (1, True)
    """

    def __init__(self, at: float | None) -> None:
        from ._kernel import C_STOP

        self.at = at if at is not None and math.isfinite(at) else None
        self._index = C_STOP
        self._arrays: list[np.ndarray] = []
        self._lock = threading.Lock()
        self._fired = False
        self._timer: threading.Timer | None = None
        if self.at is not None:
            self._timer = threading.Timer(max(0.0, self.at - time.perf_counter()), self._fire)
            self._timer.daemon = True
            self._timer.start()

    @property
    def passed(self) -> bool:
        """Whether the deadline has passed (by the clock, even if the timer is late)."""
        return self.at is not None and (self._fired or time.perf_counter() >= self.at)

    def left(self) -> float:
        """Seconds until the deadline (``inf`` without one; may be negative)."""
        return np.inf if self.at is None else self.at - time.perf_counter()

    def arm(self, ctr: np.ndarray) -> np.ndarray:
        """Register a counter array (stopped at once if the deadline has passed); returns it."""
        with self._lock:
            self._arrays.append(ctr)
            if self._fired or self.passed:
                ctr[self._index] = 1
        return ctr

    def _fire(self) -> None:
        with self._lock:
            self._fired = True
            for ctr in self._arrays:
                ctr[self._index] = 1

    def cancel(self) -> None:
        """Stop the timer thread (armed arrays keep their flags)."""
        if self._timer is not None:
            self._timer.cancel()

    def __enter__(self) -> Deadline:
        return self

    def __exit__(self, *exc: object) -> None:
        self.cancel()
