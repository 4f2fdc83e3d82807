"""Draw the report's figures: half of them in a forked child process where that is safe.

Matplotlib spends most of the paper's time laying out and rendering text, in one thread.
The figures are independent, so :func:`draw_all` splits them into two groups of about equal
cost (the largest first, each to the lighter group) and draws one group in a child made by
``os.fork`` while this process draws the other. :func:`drawn_meanwhile` is the same for
any work of this process: the paper's pipeline (:func:`flexhub.report.write.reproduce`)
starts a child on Figs. 4–6 as soon as their responses exist, and computes the rest
meanwhile. The child inherits the results and the loaded fonts; nothing is pickled. It
never returns into the caller's stack: it leaves through ``os._exit``, so no clean-up of the
caller runs twice. While both run, BLAS keeps to one thread in each
(:func:`flexhub.lti.blas.one_thread`): with its default two, on two cores, the computation
beside the child ran 2–4× slower.

The pixels do not depend on which process drew them. If the child fails, this process
draws the child's figures again itself, so an error is raised here, with its traceback,
exactly as in a serial run. If this process fails or is interrupted (Ctrl-C, or SIGTERM
turned into an interrupt), the child is killed and reaped before the error goes on, so the
caller's clean-up never races a child still writing. Without ``os.fork``, with one CPU, or
with other Python threads alive (a forked child would inherit their locks held), the
figures are drawn here one after the other.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import plotting
from ..lti import blas


@dataclass(frozen=True)
class FigureJob:
    """One figure of the report: where it goes, how to make it, and its relative cost."""

    path: Path
    make: Callable[[], Any]  # returns a matplotlib figure
    cost: float = 1.0


def draw(job: FigureJob) -> None:
    """Make one figure and save it as PNG.

    The figure is created at the resolution it is saved at (:data:`flexhub.plotting.SAVE_DPI`),
    so the text that ``tight_layout`` measured is drawn from matplotlib's cache of text
    metrics; created at another dpi, every label would be measured twice.
    """
    import matplotlib

    with matplotlib.rc_context({"figure.dpi": plotting.SAVE_DPI}):
        fig = job.make()
    plotting.save(fig, str(job.path))


def split(jobs: Sequence[FigureJob], head: float = 0.0) -> tuple[list[FigureJob], list[FigureJob]]:
    """Two groups of about equal total cost: the largest job first, each to the lighter group.

    ``head``: the cost of other work the first group's process does as well.
    """
    groups: tuple[list[FigureJob], list[FigureJob]] = ([], [])
    totals = [head, 0.0]
    for job in sorted(jobs, key=lambda j: -j.cost):
        k = 0 if totals[0] <= totals[1] else 1
        groups[k].append(job)
        totals[k] += job.cost
    return groups


def default_processes() -> int:
    """2 where a fork is possible, safe and useful (several CPUs, no other threads), else 1."""
    if not hasattr(os, "fork") or threading.active_count() > 1:
        return 1
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cpus = os.cpu_count() or 1
    return 2 if cpus > 1 else 1


def draw_all(
    jobs: Sequence[FigureJob],
    processes: int | None = None,
    meanwhile: Callable[[], None] | None = None,
    meanwhile_cost: float = 0.0,
) -> None:
    """Draw and save every figure, in two processes when ``processes`` (default: see
    :func:`default_processes`) is 2 or more.

    ``meanwhile``: other work of this process (the report's data files), done here first,
    while the child draws; ``meanwhile_cost`` is its cost in the jobs' units, so that this
    process takes that much less of the figures.
    """
    n = _processes(processes)
    mine, theirs = split(jobs, meanwhile_cost) if n > 1 and len(jobs) > 1 else (list(jobs), [])
    with drawn_meanwhile(theirs, n):
        if meanwhile is not None:
            meanwhile()
        for job in mine:
            draw(job)


@contextlib.contextmanager
def drawn_meanwhile(jobs: Sequence[FigureJob], processes: int | None = None) -> Iterator[None]:
    """Draw ``jobs`` in a forked child while the ``with`` block runs here.

    With one process (``processes`` as in :func:`draw_all`) they are drawn here after the
    block. The child starts when the block is entered, so it sees everything computed before
    and nothing after. Leaving the block waits for it; if it failed, its figures are drawn
    again here, so that its error is raised here. If the block raises (or is interrupted),
    the child is killed and reaped first.
    """
    n = _processes(processes)
    if n == 1 or not jobs or not hasattr(os, "fork"):
        yield
        for job in jobs:
            draw(job)
        return
    with blas.one_thread():  # both processes: each keeps to its core (child inherits it)
        yield from _in_child(jobs)


def _in_child(jobs: Sequence[FigureJob]) -> Iterator[None]:
    pid = os.fork()
    if pid == 0:  # the child: draw, then leave without unwinding the parent's stack
        code = 1
        try:
            signal.signal(signal.SIGINT, signal.SIG_DFL)
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            signal.pthread_sigmask(signal.SIG_SETMASK, set())
            for job in jobs:
                draw(job)
            code = 0
        finally:
            os._exit(code)
    failed = True
    try:
        yield
        failed = False
    finally:
        if failed:
            _kill(pid)
        status = _reap(pid)
    if status != 0:
        for job in jobs:  # the child failed: again here, where its error can be seen
            draw(job)


def _processes(processes: int | None) -> int:
    n = default_processes() if processes is None else processes
    if n < 1:
        raise ValueError(f"processes must be at least 1, got {n}")
    return n


def _kill(pid: int) -> None:
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def _reap(pid: int) -> int:
    """Wait for the child, through interrupts; its exit code (negative: killed by a signal)."""
    pending: BaseException | None = None
    code = 1
    while True:
        try:
            code = os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
            break
        except ChildProcessError:  # already reaped elsewhere: its result is unknown
            break
        except KeyboardInterrupt as exc:  # Ctrl-C while waiting: kill it, and still reap it
            pending = exc
            _kill(pid)
    if pending is not None:
        raise pending
    return code
