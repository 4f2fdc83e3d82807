"""One BLAS thread around small dense linear algebra, where threadpoolctl is installed.

OpenBLAS starts as many threads as cores for every call. For the small dense problems of this
package (assumed modes, dense finite elements, modal closed loops: a few hundred unknowns) the
threads cost more than they save, and on a busy machine they oversubscribe the cores: an
``AssumedModesModel(20)`` was measured 2.7× slower with the default two threads than with one
while two other processes ran. :func:`small_dense` limits BLAS to one thread for problems up to
:data:`SMALL` unknowns and leaves larger ones alone. Without threadpoolctl (the optional extra
``flexhub[threads]``) it does nothing.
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
    global _controller
    if ThreadpoolController is None or n > SMALL:
        yield
        return
    if _controller is None:
        _controller = ThreadpoolController()
    with _controller.limit(limits=1, user_api="blas"):
        yield
