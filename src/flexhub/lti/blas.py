"""One BLAS thread around small dense linear algebra, where threadpoolctl is installed.

OpenBLAS starts as many threads as cores for every call. For the small dense problems of this
package (assumed modes, dense finite elements, modal closed loops: a few hundred unknowns) the
threads cost more than they save, and on a busy machine they oversubscribe the cores: an
``AssumedModesModel(20)`` was measured 2.7× slower with the default two threads than with one
while two other processes ran. :func:`small_dense` limits BLAS to one thread for problems up to
:data:`SMALL` unknowns and leaves larger ones alone. :func:`one_thread` limits it whatever the
sizes, for work that shares the cores with another process of this package (the report's
figures drawn in a forked child: with two BLAS threads the report's computation beside it
ran 2–4× slower). Without threadpoolctl (in the extras ``threads`` and ``plot``) both do
nothing.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

try:
    from threadpoolctl import ThreadpoolController
except ImportError:  # optional: without it, BLAS keeps its own thread count
    ThreadpoolController = None

#: Unknowns up to which a dense problem runs on one BLAS thread.
SMALL = 600
_controller: Any = None


@contextlib.contextmanager
def small_dense(n: int) -> Iterator[None]:
    """Run the block on one BLAS thread if the problem has at most :data:`SMALL` unknowns.

    Parameters
    ----------
    n
        The problem's size (the matrix order).
    """
    if n > SMALL:
        yield
        return
    with one_thread():
        yield


@contextlib.contextmanager
def one_thread() -> Iterator[None]:
    """Run the block on one BLAS thread (if threadpoolctl is installed), then restore the count."""
    global _controller
    if ThreadpoolController is None:
        yield
        return
    if _controller is None:
        _controller = ThreadpoolController()
    with _controller.limit(limits=1, user_api="blas"):
        yield
