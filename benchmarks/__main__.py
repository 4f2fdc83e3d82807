"""flexhub benchmarks: every main path, side by side with what a user would use instead.

    python -m benchmarks              # full sizes; writes benchmarks/results.json and .md
    python -m benchmarks --smoke      # tiny sizes, for CI (asserts nothing about speed)

Each figure is the median of repeated runs after a warm-up. Comparisons run in one process,
one right after the other, and are reported as ratios: absolute times drift on a shared
machine, ratios much less.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import itertools
import json
import os
import platform
import statistics
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import scipy

import flexhub
from flexhub import AssumedModesModel, ExactModel, FiniteElementModel, HubBeam
from flexhub.approx.assumed_modes import IllConditionedWarning

HERE = Path(__file__).resolve().parent
#: Points a chunked floor takes at a time: the exact model's own chunk (its fields and θ/u).
_FLOOR_CHUNK = 16384


def timeit(func: Callable[[], Any], repeat: int, warmup: int = 1) -> float:
    """Median wall time of ``func`` in seconds, after ``warmup`` untimed calls."""
    for _ in range(warmup):
        func()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        func()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def timeit_side(*funcs: Callable[[], Any], repeat: int, warmup: int = 1) -> list[float]:
    """Median wall times of each of ``funcs``, timed in turn (a, b, ..., a, b, ...) so that a
    change in the machine's load falls on all of them alike."""
    for _ in range(warmup):
        for f in funcs:
            f()
    times: list[list[float]] = [[] for _ in funcs]
    for _ in range(repeat):
        for f, out in zip(funcs, times, strict=True):
            t0 = time.perf_counter()
            f()
            out.append(time.perf_counter() - t0)
    return [statistics.median(ts) for ts in times]


def machine() -> dict[str, Any]:
    info: dict[str, Any] = {
        "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "flexhub": flexhub.__version__,
    }
    try:
        import control

        info["control"] = control.__version__
    except ImportError:  # pragma: no cover
        info["control"] = None
    return info


def bench_frf(sizes: dict[str, int], repeat: int) -> dict[str, Any]:
    """1. Exact hub_angle against python-control on the 20-mode assumed-modes state space."""
    import control

    system = HubBeam.paper()
    exact = ExactModel(system)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        am = AssumedModesModel(system, 20)
    sys_am = am.to_control(outputs=("hub",))
    n = sizes["frf_points"]
    omega = np.geomspace(0.1, 1000.0, n)
    t_exact = timeit(lambda: exact.hub_angle(1j * omega), repeat)
    t_ctrl = timeit(lambda: control.frequency_response(sys_am, omega), max(1, repeat // 2))
    g_exact = exact.hub_angle(1j * omega)
    g_am = np.asarray(control.frequency_response(sys_am, omega).complex).reshape(-1)
    rel = np.abs(g_am - g_exact) / np.abs(g_exact)
    import scipy.signal as ss

    A, B, C, D = (np.asarray(v) for v in (sys_am.A, sys_am.B, sys_am.C, sys_am.D))
    lti = ss.StateSpace(A, B, C, D)
    t_sig = timeit(lambda: ss.freqresp(lti, w=omega), max(1, repeat // 2))
    big = np.geomspace(0.1, 1000.0, sizes["frf_big"])
    s_big = 1j * big
    # the floor: the transcendental calls θ/u needs (e^{−λ}, cos λ, sin λ) on the same λ
    lam = np.sqrt(big / system.frequency_scale)
    # with the compiled kernels (flexhub[fast], FLEXHUB_COMPILED=1) where numba is installed,
    # timed in turn with the numpy path and the floor
    from flexhub.exact import compiled

    def kernels_on(s: np.ndarray) -> Any:
        compiled.use(True)
        try:
            return exact.hub_angle(s)
        finally:
            compiled.use(None)

    def with_kernels() -> Any:
        return kernels_on(s_big)

    try:
        import numba  # noqa: F401

        kernels: list[Callable[[], Any]] = [with_kernels]
        compiled_diff = {"differing": int(np.sum(with_kernels() != exact.hub_angle(s_big)))}
    except ImportError:
        kernels, compiled_diff = [], {}
    # the two regimes apart, the same number of points each: λ ≤ 1.5 (the series branch)
    # and λ > 1.5, on s = jω, timed in turn
    half = big.size // 2
    s_series = 1j * system.frequency_scale * np.geomspace(1e-3, 1.5, half) ** 2
    s_rest = 1j * system.frequency_scale * np.geomspace(1.5 * (1 + 1e-12), 40.0, half) ** 2
    t_series, t_rest = timeit_side(
        lambda: exact.hub_angle(s_series), lambda: exact.hub_angle(s_rest), repeat=repeat
    )
    ref = _reference()
    mp_err, n_mp = None, 0
    if ref is not None:  # accuracy: sampled points of the grid against the mpmath BVP
        pick = np.unique(np.geomspace(1, big.size, sizes["frf_mp"]).astype(int) - 1)
        g = exact.hub_angle(s_big[pick])
        mp_err = max(
            abs(complex(g[i]) / ref.reference(system, complex(s_big[k]))["theta"] - 1)
            for i, k in enumerate(pick)
        )
        n_mp = int(pick.size)
    # the floor, the better of two ways: the calls on the whole arrays, and in chunks into
    # outputs made once (no temporaries faulting in fresh pages, as the exact path's chunks)
    outs = [np.empty(lam.shape) for _ in range(3)]

    def floor_chunks() -> None:
        for i in range(0, lam.size, _FLOOR_CHUNK):
            part = lam[i : i + _FLOOR_CHUNK]
            np.exp(np.negative(part), out=outs[0][i : i + _FLOOR_CHUNK])
            np.cos(part, out=outs[1][i : i + _FLOOR_CHUNK])
            np.sin(part, out=outs[2][i : i + _FLOOR_CHUNK])

    t_big, t_floor_whole, t_floor_chunks, *t_kern = timeit_side(
        lambda: exact.hub_angle(s_big),
        lambda: (np.exp(-lam), np.cos(lam), np.sin(lam)),
        floor_chunks,
        *kernels,
        repeat=repeat,
    )
    t_floor = min(t_floor_whole, t_floor_chunks)
    # complex s (off the axis): two complex exponentials a point, timed in turn with it
    zs = lam * np.exp(0.3j)
    couts = [np.empty(zs.shape, dtype=complex) for _ in range(2)]

    def cfloor_chunks() -> None:
        for i in range(0, zs.size, _FLOOR_CHUNK):
            part = zs[i : i + _FLOOR_CHUNK]
            np.exp(np.negative(part), out=couts[0][i : i + _FLOOR_CHUNK])
            np.exp(1j * part, out=couts[1][i : i + _FLOOR_CHUNK])

    s_c = 1j * big * np.exp(-0.6j)  # |s| as on the axis, 0.6 rad into the left half-plane

    # (no compiled kernel at complex s: with FLEXHUB_COMPILED=1 the numpy path runs there)
    t_cbig, t_cfloor_whole, t_cfloor_chunks = timeit_side(
        lambda: exact.hub_angle(s_c),
        lambda: (np.exp(-zs), np.exp(1j * zs)),
        cfloor_chunks,
        repeat=repeat,
    )
    t_cfloor = min(t_cfloor_whole, t_cfloor_chunks)
    mp_cerr = None
    if ref is not None:  # the same sampled points, off the axis
        gc = exact.hub_angle(s_c[pick])
        mp_cerr = max(
            abs(complex(gc[i]) / ref.reference(system, complex(s_c[k]))["theta"] - 1)
            for i, k in enumerate(pick)
        )
    return {
        "scipy_signal_points_per_s": n / t_sig,
        "floor_ns_per_point": 1e9 * t_floor / big.size,
        "mp_max_rel_error": mp_err,
        "mp_points": n_mp,
        "complex_mp_max_rel_error": mp_cerr,
        "series_ns_per_point": 1e9 * t_series / half,
        "rest_ns_per_point": 1e9 * t_rest / half,
        "complex_ns_per_point": 1e9 * t_cbig / big.size,
        "complex_floor_ns_per_point": 1e9 * t_cfloor / big.size,
        "points": n,
        "exact_points_per_s": n / t_exact,
        "control_points_per_s": n / t_ctrl,
        "speedup_exact_over_control": t_ctrl / t_exact,
        "assumed_modes_rel_error_median": float(np.median(rel)),
        "assumed_modes_rel_error_max": float(np.max(rel)),
        "exact_points_per_s_at_big": sizes["frf_big"] / t_big,
        "exact_ns_per_point_at_big": 1e9 * t_big / sizes["frf_big"],
        "big_points": sizes["frf_big"],
        "compiled_ns_per_point": 1e9 * t_kern[0] / big.size if t_kern else None,
        "compiled_differing": compiled_diff.get("differing"),
    }


def _reference() -> Any:
    """The tests' mpmath references (``tests/reference.py``, written apart from the code under
    test), or ``None`` without mpmath."""
    import importlib.util

    try:
        import mpmath  # noqa: F401
    except ImportError:
        return None
    path = HERE.parent / "tests" / "reference.py"
    spec = importlib.util.spec_from_file_location("flexhub_tests_reference", path)
    if spec is None or spec.loader is None:
        return None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _modes_against_mpmath(exact: ExactModel, modes: list[int]) -> dict[str, float] | None:
    """Relative error of sampled exact frequencies against mpmath roots (by mode number)."""
    ref = _reference()
    if ref is None:
        return None
    w = exact.natural_frequencies(max(modes))
    fs = exact.system.frequency_scale
    out = {}
    for k in modes:
        lam = ref.roots_mp(exact.system, [float(np.sqrt(w[k - 1] / fs))], "free")[0]
        out[str(k)] = float(abs(w[k - 1] / (fs * lam**2) - 1))
    return out


def _design_loop(system: HubBeam, have_numba: bool, repeat: int, n: int = 20) -> dict[str, Any]:
    """The first n frequencies of a new system each call (its tip mass changed, as a design
    loop does): every per-system table is made again. Timed in turn with the same system
    each call, with the compiled kernels, and with assumed modes (N = n) of new systems."""
    from flexhub.exact import compiled

    masses = itertools.count()

    def new() -> HubBeam:
        return system.replace(tip_mass=0.1 + 1e-9 * next(masses))  # never the same twice

    def with_kernels() -> Any:
        compiled.use(True)
        try:
            return ExactModel(new()).natural_frequencies(n)
        finally:
            compiled.use(None)

    def assumed() -> Any:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IllConditionedWarning)
            return AssumedModesModel(new(), n).natural_frequencies(n)

    funcs = [
        lambda: ExactModel(new()).natural_frequencies(n),
        lambda: ExactModel(system).natural_frequencies(n),
        assumed,
    ]
    t_new, t_same, t_am, *t_kern = timeit_side(
        *funcs, *([with_kernels] if have_numba else []), repeat=5 * repeat
    )
    exact_w = ExactModel(system).natural_frequencies(n)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        am_err = np.abs(AssumedModesModel(system, n).natural_frequencies(n) / exact_w - 1)
    return {
        "modes": n,
        "new_system_seconds": t_new,
        "same_system_seconds": t_same,
        "compiled_new_system_seconds": t_kern[0] if t_kern else None,
        "assumed_modes_seconds": t_am,
        "assumed_modes_max_rel_error": float(am_err.max()),
    }


def bench_modes(sizes: dict[str, int], repeat: int) -> dict[str, Any]:
    """2. Exact natural frequencies against a finite-element model sized for 100 modes."""
    system = HubBeam.paper()
    exact = ExactModel(system)
    from flexhub.exact import compiled, modes
    from flexhub.exact.functions import characteristic_one, characteristic_real

    out: dict[str, Any] = {
        "exact_seconds": {},
        "floor_seconds": {},
        "one_function_seconds": {},
        "compiled_seconds": {},
        "compiled_max_ulps": {},
    }

    def kernels_on(n: int) -> np.ndarray:
        compiled.use(True)
        try:
            return ExactModel(system).natural_frequencies(n)
        finally:
            compiled.use(None)

    try:
        import numba  # noqa: F401

        have_numba = True
    except ImportError:
        have_numba = False
    for n in sizes["modes"]:
        lam = np.sqrt(exact.natural_frequencies(n) / system.frequency_scale)
        # with the compiled kernels (flexhub[fast]) where numba is installed, in turn too
        kern: list[Callable[[], Any]] = [lambda n=n: kernels_on(n)] if have_numba else []
        # a fresh model each time (ExactModel remembers the frequencies it has computed),
        # timed in turn with the floor: one evaluation of the characteristic functions the
        # count needs at n points, and the leaner one, the one function refined on, alone:
        # the better of the whole array at once and cache-sized chunks (the whole array's
        # large temporaries fault in fresh pages, or not, as the allocator's state has it)
        t, fl, one_whole, one_chunks, *t_kern = timeit_side(
            lambda n=n: ExactModel(system).natural_frequencies(n),
            lambda lam=lam: characteristic_real(lam, *system.dimensionless),
            lambda lam=lam: characteristic_one(lam, system.dimensionless, "free"),
            lambda lam=lam: modes._char(system.dimensionless, lam, "free"),
            *kern,
            repeat=repeat,
        )
        one = min(one_whole, one_chunks)
        if t_kern:
            w = exact.natural_frequencies(n)
            out["compiled_seconds"][str(n)] = t_kern[0]
            out["compiled_max_ulps"][str(n)] = float(
                np.max(np.abs(kernels_on(n) - w) / np.spacing(w))
            )
        out["exact_seconds"][str(n)] = t
        out["floor_seconds"][str(n)] = fl
        out["one_function_seconds"][str(n)] = one
    out["design_loop"] = _design_loop(system, have_numba, repeat)
    out["mp_rel_error"] = _modes_against_mpmath(exact, sizes["modes_mp"])
    n_fem = sizes["fem_modes"]
    ref = exact.natural_frequencies(n_fem)
    fem_rows = []
    for e in sizes["fem_elements"]:

        def run(e: int = e) -> np.ndarray:
            return FiniteElementModel(system, e).natural_frequencies(n_fem)

        t = timeit(run, max(1, repeat // 3))
        err = np.abs(run() / ref - 1)
        fem_rows.append(
            {
                "elements": e,
                "seconds": t,
                "max_rel_error": float(err.max()),
                "rel_error_mode1": float(err[0]),
            }
        )
    t_ex = timeit(lambda: ExactModel(system).natural_frequencies(n_fem), repeat)
    out.update({"fem_modes": n_fem, "fem": fem_rows, "exact_seconds_fem_modes": t_ex})
    return out


def bench_assumed_modes(sizes: dict[str, int], repeat: int) -> dict[str, Any]:
    """3. Assembly plus eigen-solution of the assumed-modes model, timed in turn with its
    floors, all on the BLAS threads flexhub.lti.blas gives small dense problems."""
    from flexhub.lti import blas

    system = HubBeam.paper()
    out = {}
    for n in sizes["am"]:

        def run(n: int = n) -> None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", IllConditionedWarning)
                AssumedModesModel(system, n).natural_frequencies(min(6, n))

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IllConditionedWarning)
            am = AssumedModesModel(system, n)
        K, M = np.asarray(am.stiffness_matrix), np.asarray(am.mass_matrix)
        # the square-root form's own floor: the values-only SVD of G D R⁻¹ (DiscreteModel's
        # _modes, which keeps mode 1's accuracy where eigh(K, M) would square its error)
        d = 1.0 / np.sqrt(np.diag(M))
        R = scipy.linalg.cholesky(M * np.outer(d, d))
        A = scipy.linalg.solve_triangular(R, (am.strain_matrix() * d).T, trans="T").T
        with blas.small_dense(A.shape[1]):
            out[str(n)], out[f"{n}_eigh"], out[f"{n}_svd"] = timeit_side(
                run,
                lambda K=K, M=M: scipy.linalg.eigh(K, M, eigvals_only=True),
                lambda A=A: scipy.linalg.svd(A, compute_uv=False),
                repeat=repeat,
            )
        k = min(6, n)
        ref = ExactModel(system).natural_frequencies(k)
        out.setdefault("errors", {})[str(n)] = float(
            np.max(np.abs(am.natural_frequencies(k) / ref - 1))
        )
    return out


def bench_blas_threads(repeat: int) -> dict[str, Any]:
    """3b. Small dense linear algebra on a busy machine: BLAS at its default thread count
    against one thread (:mod:`flexhub.lti.blas`), side by side, while one other process
    keeps one of the cores busy (as on a shared machine, or beside the report's child)."""
    from flexhub.lti import blas

    system = HubBeam.paper()

    def work() -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IllConditionedWarning)
            AssumedModesModel(system, 20).natural_frequencies(6)
        FiniteElementModel(system, 100).natural_frequencies(20)

    if blas.ThreadpoolController is None:
        return {"available": False}
    controller = blas.ThreadpoolController()
    default = sorted({int(i["num_threads"]) for i in controller.info() if i["user_api"] == "blas"})

    def unlimited() -> None:
        saved, blas.ThreadpoolController = blas.ThreadpoolController, None
        saved_controller, blas._controller = blas._controller, None
        try:
            work()
        finally:
            blas.ThreadpoolController, blas._controller = saved, saved_controller

    idle_default, idle_one = timeit_side(unlimited, work, repeat=repeat)
    pid = os.fork()
    if pid == 0:  # the other process: a busy loop until it is killed
        while True:
            pass
    try:
        busy_default, busy_one = timeit_side(unlimited, work, repeat=repeat)
    finally:
        os.kill(pid, 9)
        os.waitpid(pid, 0)
    return {
        "available": True,
        "default_threads": default,
        "idle_default": idle_default,
        "idle_one": idle_one,
        "busy_default": busy_default,
        "busy_one": busy_one,
    }


def bench_import(repeat: int) -> dict[str, float]:
    """9. ``import flexhub`` in a new interpreter, and its first model, beside the
    interpreter alone and numpy's own import (the floor of anything that computes)."""
    import subprocess

    def cmd(code: str) -> Callable[[], None]:
        return lambda: subprocess.run([sys.executable, "-c", code], check=True)

    bare, numpy_, flex, model = timeit_side(
        cmd("pass"),
        cmd("import numpy"),
        cmd("import flexhub"),
        cmd("import flexhub; flexhub.ExactModel(flexhub.HubBeam.paper())"),
        repeat=repeat,
    )
    return {"python": bare, "numpy": numpy_, "flexhub": flex, "first_model": model}


def bench_paper(repeat: int) -> dict[str, float]:
    """4. flexhub paper end to end (compute and write everything, as the CLI does), as it runs
    by default and all in this one process; beside them the floor of the serial run, the
    figures' drawing alone (matplotlib), which two processes share."""
    from flexhub.report.figures import default_processes, draw_all
    from flexhub.report.paper import compute
    from flexhub.report.write import reproduce, sections

    def run(processes: int | None) -> None:
        with tempfile.TemporaryDirectory() as d:
            reproduce(Path(d) / "out", processes=processes)

    res = compute()

    def figures_alone() -> None:
        with tempfile.TemporaryDirectory() as d:
            draw_all(sections(res, Path(d))[1], 1)

    default, serial, drawing = timeit_side(
        lambda: run(None), lambda: run(1), figures_alone, repeat=repeat
    )
    return {
        "default": default,
        "serial": serial,
        "drawing": drawing,
        "processes": default_processes(),
    }


def bench_deflection(sizes: dict[str, int], repeat: int) -> dict[str, Any]:
    """5. deflection at 100 positions times 10,000 frequencies."""
    system = HubBeam.paper()
    exact = ExactModel(system)
    x = np.linspace(0.0, system.length, sizes["defl_x"])
    w = np.geomspace(0.1, 1000.0, sizes["defl_w"])
    # the floor: e^{−λx̂}, e^{−λ(1−x̂)} and e^{iλx̂} (cos, sin) at every point
    lx = np.sqrt(w / system.frequency_scale)[:, None] * (x / system.length)[None, :]
    lam = np.sqrt(w / system.frequency_scale)[:, None]
    sg, xg = 1j * w[:, None], x[None, :]
    t, t_slope, t_moment, t_floor = timeit_side(
        lambda: exact.deflection(sg, xg),
        lambda: exact.slope(sg, xg),
        lambda: exact.bending_moment(sg, xg),
        lambda: (np.exp(-lx), np.exp(lx - lam), np.cos(lx), np.sin(lx)),
        repeat=repeat,
    )
    # linear in the number of points: the same x with 100× fewer and 10× more frequencies
    scaling = []
    for nw in sizes["defl_scaling_w"]:
        ws = np.geomspace(0.1, 1000.0, nw)
        ls = np.sqrt(ws / system.frequency_scale)[:, None] * (x / system.length)[None, :]
        ss_, fl = 1j * ws[:, None], np.sqrt(ws / system.frequency_scale)[:, None]
        tp, tf = timeit_side(
            lambda ss_=ss_: exact.deflection(ss_, xg),
            lambda ls=ls, fl=fl: (np.exp(-ls), np.exp(ls - fl), np.cos(ls), np.sin(ls)),
            repeat=max(1, repeat // 2),
        )
        scaling.append(
            {"points": nw * x.size, "ns_per_point": 1e9 * tp / (nw * x.size), "ratio": tp / tf}
        )
    # accuracy: the real-axis route against the complex 5×5 route (s nudged off the axis);
    # the tests hold both to mpmath
    g = exact.deflection(1j * w[:, None], x[None, :])
    h = exact.deflection(1e-300 + 1j * w[:, None], x[None, :])
    agree = float(np.max(np.abs(g - h)) / np.max(np.abs(h)))
    # a single-x FRF (tip deflection) against θ/u, per frequency, on the same ω
    wt = np.geomspace(0.1, 1000.0, sizes["frf_points"] * 10)
    t_tip = timeit(lambda: exact.deflection(1j * wt, system.length), repeat)
    t_hub = timeit(lambda: exact.hub_angle(1j * wt), repeat)
    return {
        "floor_seconds": t_floor,
        "positions": x.size,
        "frequencies": w.size,
        "seconds": t,
        "moment_seconds": t_moment,
        "slope_seconds": t_slope,
        "scaling": scaling,
        "points_per_s": x.size * w.size / t,
        "agreement_with_complex_route": agree,
        "tip_frf_ns_per_frequency": 1e9 * t_tip / wt.size,
        "hub_angle_ns_per_frequency": 1e9 * t_hub / wt.size,
    }


def bench_fe_transfer(sizes: dict[str, int], repeat: int) -> dict[str, Any]:
    """5b. finite-element θ/u per frequency at a large mesh: banded arrow solve vs sparse LU."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    system = HubBeam.paper()
    fe = FiniteElementModel(system, sizes["fe_elements"])
    w = np.array([0.7, 51.7, 300.0, 2000.0])
    import scipy.linalg as sla

    fe.hub_angle(1j * w[:1])  # the banded form is built once
    band = fe._banded
    rhs = np.ones(band["perm"].size)

    def floor() -> Any:
        # what any banded route pays: LAPACK's LU of the same band at each ω and one solve
        out = []
        for wi in w:
            ab = band["M"] * -(wi**2)
            ab += band["A0"]
            lu, piv, _ = sla.lapack.dgbtrf(ab, *band["l_u"], overwrite_ab=1)
            out.append(sla.lapack.dgbtrs(lu, *band["l_u"], rhs, piv)[0])
        return out

    t_band, t_floor = (
        t / w.size
        for t in timeit_side(lambda: fe.hub_angle(1j * w), floor, repeat=max(1, repeat // 2))
    )
    M = sp.csc_matrix(fe.mass_matrix, dtype=complex)
    G = sp.csc_matrix(fe.strain_matrix(), dtype=complex)
    m = G.shape[0]
    A0 = sp.bmat([[-sp.identity(m, dtype=complex, format="csc"), G], [G.T, None]], format="csc")
    Mp = sp.block_diag([sp.csc_matrix((m, m), dtype=complex), M], format="csc")
    b = np.zeros(A0.shape[0], dtype=complex)
    b[m] = 1.0

    def lu() -> Any:
        return [spla.spsolve(A0 + (1j * wi) ** 2 * Mp, b)[m] for wi in w]

    t_lu = timeit(lu, max(1, repeat // 3)) / w.size
    ex = ExactModel(system).hub_angle(1j * w)
    err = float(np.max(np.abs(fe.hub_angle(1j * w) / ex - 1)))
    return {
        "elements": sizes["fe_elements"],
        "banded_seconds": t_band,
        "band_floor_seconds": t_floor,
        "lu_seconds": t_lu,
        "max_error_vs_exact": err,
    }


def bench_feedback(sizes: dict[str, int], repeat: int) -> dict[str, Any]:
    """6. Certified exact closed-loop poles against eigvals of a finite-element closed loop."""
    system = HubBeam.paper()
    exact = ExactModel(system)
    law = flexhub.PD(13.048, 18.27)
    n = sizes["cl_poles"]
    t_exact = timeit(lambda: ExactModel(system).closed_loop(law).poles(n), repeat)  # no cache
    loop = exact.closed_loop(law)
    p_ex = loop.poles(n)
    cert = loop.certificate(n)
    radius, count = cert.radius, cert.count
    fe = FiniteElementModel(system, sizes["cl_elements"]).closed_loop(law)
    A = fe._matrices(())[0]
    t_eig = timeit(lambda: np.linalg.eigvals(A), repeat)
    k = min(n, A.shape[0] // 2 - 2)
    p_fe = fe.poles(k)
    err = np.abs(p_fe - p_ex[:k]) / np.abs(p_ex[:k])
    t_margins = timeit(lambda: ExactModel(system).closed_loop(law).margins(), repeat)
    logf = loop.log_characteristic
    pts = p_ex * (1 + 1e-3)
    t_eval = timeit(lambda: logf(pts), repeat)
    return {
        "poles": n,
        "exact_seconds": t_exact,
        "certified_radius_rad_s": radius,
        "zeros_counted": count.zeros,
        "contour_points": count.points,
        "fe_elements": sizes["cl_elements"],
        "fe_states": int(A.shape[0]),
        "fe_eigvals_seconds": t_eig,
        "fe_max_rel_error": float(err.max()),
        "fe_rel_error_pole2": float(err[1]) if err.size > 1 else float("nan"),
        "margins_seconds": t_margins,
        "one_evaluation_seconds": t_eval,
        "ratio_to_one_evaluation": t_exact / t_eval,
    }


def bench_time(sizes: dict[str, int], repeat: int) -> dict[str, Any]:
    """7. Bang-bang slew responses: exact per-piece integration against python-control."""
    import control

    system = HubBeam.paper()
    exact = ExactModel(system)
    slew = flexhub.rest_to_rest("bang-bang", 1.0, 10.0, system.total_inertia)
    t = np.linspace(0.0, 15.0, sizes["time_points"])
    outs = ("hub", "tip", "moment@0")
    big = exact.modal_model(sizes["time_modes"], static_correction=True)
    phase = np.outer(big.omega, t)
    t_exp = timeit(lambda: np.exp(1j * phase), max(1, repeat // 2))
    # the arithmetic floor: the outputs are Im(W e^{λt}) for 3 rows of weights, 3·N·T terms
    # of which only the imaginary part is needed, Re W Im e + Im W Re e: 2·3·N·T real
    # multiply-adds, as one real matrix product of that size (as BLAS does it), timed side
    # by side with the slew
    n_modes = big.omega.size
    w_rows = np.ones((3 * (t.size // 64 + 1), 2 * n_modes))
    e_block = np.ones((2 * n_modes, 64))
    t_big, t_floor = timeit_side(
        lambda: big.forced_response(t, slew, outs),
        lambda: w_rows @ e_block,
        repeat=max(1, repeat // 2),
    )
    # side by side with python-control on the same reduced model and grid
    small = exact.modal_model(sizes["time_modes_ctrl"])
    sys_c = small.state_space(outs).to_control()
    u = slew(t)
    t_ours = timeit(lambda: small.forced_response(t, slew, outs), repeat)
    t_ctrl = timeit(lambda: control.forced_response(sys_c, t, u), max(1, repeat // 2))
    ours = small.forced_response(t, slew, outs)["hub"]
    theirs = np.asarray(control.forced_response(sys_c, t, u).outputs)[0]
    import scipy.signal as ss

    lti = ss.StateSpace(*(np.asarray(v) for v in (sys_c.A, sys_c.B, sys_c.C, sys_c.D)))
    t_lsim = timeit(lambda: ss.lsim(lti, u, t), max(1, repeat // 2))
    lsim_hub = np.asarray(ss.lsim(lti, u, t)[1])[:, 0]
    return {
        "time_points": t.size,
        "modes": sizes["time_modes"],
        "exact_seconds": t_big,
        "floor_seconds": t_floor,
        "exp_grid_seconds": t_exp,
        "modes_ctrl": sizes["time_modes_ctrl"],
        "ours_seconds_same_model": t_ours,
        "control_seconds": t_ctrl,
        "control_hub_error_rad": float(np.max(np.abs(theirs - ours))),
        "lsim_seconds": t_lsim,
        "lsim_hub_error_rad": float(np.max(np.abs(lsim_hub - ours))),
    }


FULL = {
    "fe_elements": 3000,
    "frf_points": 2000,
    "frf_big": 1_000_000,
    "modes": [100, 1000, 10000, 100000],
    "fem_modes": 100,
    "fem_elements": [100, 200, 400, 600, 2000, 5000],
    "am": [20, 100, 200],
    "modes_mp": [1, 10, 100, 1000],
    "frf_mp": 40,
    "defl_x": 100,
    "defl_w": 10_000,
    "defl_scaling_w": [100, 100_000],
    "cl_poles": 100,
    "cl_elements": 100,
    "sweep_grid": 100,
    "sweep_dask": 40,
    "time_points": 10_000,
    "time_modes": 1000,
    "time_modes_ctrl": 100,
}
SMOKE = {
    "fe_elements": 700,
    "frf_points": 50,
    "frf_big": 2000,
    "modes": [10, 50],
    "fem_modes": 10,
    "fem_elements": [20],
    "am": [5, 10],
    "modes_mp": [1, 10],
    "frf_mp": 5,
    "defl_x": 5,
    "defl_w": 20,
    "defl_scaling_w": [4, 100],
    "cl_poles": 10,
    "cl_elements": 10,
    "sweep_grid": 4,
    "sweep_dask": 2,
    "time_points": 200,
    "time_modes": 20,
    "time_modes_ctrl": 10,
}


def _num(v: float | None) -> float:
    """A measured figure, NaN where it was not measured (no mpmath)."""
    return float("nan") if v is None else v


def markdown(res: dict[str, Any]) -> str:
    m = res["machine"]
    f = res["frf"]
    lines = [
        "# flexhub benchmark results",
        "",
        f"Measured {m['date']} on {m['platform']} ({m['cpus']} CPUs), Python {m['python']}, "
        f"numpy {m['numpy']}, scipy {m['scipy']}, python-control {m['control']}. "
        f"Medians after a warm-up{'; SMOKE sizes' if res['smoke'] else ''}.",
        "",
        "| benchmark | flexhub | alternative | ratio |",
        "|---|---|---|---|",
        f"| 1. θ/u on {f['points']} ω in [0.1, 1000] rad/s | exact: "
        f"{f['exact_points_per_s']:.3g} points/s | python-control, 20 assumed modes: "
        f"{f['control_points_per_s']:.3g} points/s | {f['speedup_exact_over_control']:.0f}× |",
        f"| 1. same, scipy.signal | | `scipy.signal.freqresp`, 20 assumed modes: "
        f"{f['scipy_signal_points_per_s']:.3g} points/s | "
        f"{f['exact_points_per_s'] / f['scipy_signal_points_per_s']:.0f}× |",
        f"| 1. θ/u on s = jω, {f['big_points']} points | {f['exact_ns_per_point_at_big']:.0f} ns "
        f"a point (floor: numpy's exp, cos, sin on the same λ, the better of whole arrays "
        f"and chunks, "
        f"{f['floor_ns_per_point']:.0f} ns; largest relative error at "
        f"{f['mp_points']} sampled points against mpmath: "
        f"{_num(f['mp_max_rel_error']):.1e}) | | "
        f"{f['exact_ns_per_point_at_big'] / f['floor_ns_per_point']:.2g}× floor |",
        f"| 1. same, the two regimes apart ({f['big_points'] // 2} points each) | λ ≤ 1.5 (the "
        f"series, a ratio of two polynomials in μ): {f['series_ns_per_point']:.0f} ns a point | "
        f"λ > 1.5: {f['rest_ns_per_point']:.0f} ns a point | "
        f"{f['series_ns_per_point'] / f['rest_ns_per_point']:.2g}× |",
        *(
            [
                f"| 1. same, compiled kernels (`flexhub[fast]`, `FLEXHUB_COMPILED=1`) | "
                f"{f['compiled_ns_per_point']:.0f} ns a point (the numpy path's values bit for "
                f"bit: {f['compiled_differing']} of {f['big_points']} differ) | | "
                f"{f['compiled_ns_per_point'] / f['floor_ns_per_point']:.2g}× floor |"
            ]
            if f.get("compiled_ns_per_point")
            else []
        ),
        f"| 1. θ/u at complex s, {f['big_points']} points | {f['complex_ns_per_point']:.0f} ns "
        f"a point (floor: two complex exp, the better of whole arrays and chunks, "
        f"{f['complex_floor_ns_per_point']:.0f} ns; largest "
        f"relative error at the same {f['mp_points']} points, 0.6 rad off the axis, against "
        f"mpmath: {_num(f['complex_mp_max_rel_error']):.1e}) | | "
        f"{f['complex_ns_per_point'] / f['complex_floor_ns_per_point']:.2g}× floor |",
    ]
    mo = res["modes"]
    for n, t in mo["exact_seconds"].items():
        fl = mo["floor_seconds"][n]
        one = mo["one_function_seconds"][n]
        lines.append(
            f"| 2. first {n} exact free-hub frequencies | {1e3 * t:.1f} ms (floor: the four "
            f"characteristic functions the count needs at {n} points once, {1e3 * fl:.2f} ms; "
            f"the one function refined on, alone, {1e3 * one:.2f} ms: {t / one:.3g}×) | "
            + (
                f"compiled kernels (`flexhub[fast]`, grid and Halley steps): {1e3 * tk:.2f} "
                f"ms, {tk / one:.3g}× "
                "the one function ("
                + (
                    f"frequencies within {ulps:.0f} ulp of the numpy path's)"
                    if (ulps := mo["compiled_max_ulps"][n])
                    else "the numpy path's frequencies to the last bit)"
                )
                if (tk := mo.get("compiled_seconds", {}).get(n))
                else ""
            )
            + f" | {t / fl:.3g}× floor |"
        )
    if dl := mo.get("design_loop"):
        kern = dl.get("compiled_new_system_seconds")
        lines.append(
            f"| 2. design loop: the first {dl['modes']} frequencies of a new system each call "
            f"(`replace(tip_mass=...)`) | exact: {1e3 * dl['new_system_seconds']:.2f} ms (the "
            f"same system each call: {1e3 * dl['same_system_seconds']:.2f} ms"
            + (f"; compiled kernels: {1e3 * kern:.2f} ms" if kern else "")
            + f") | assumed modes N={dl['modes']} of the same new systems: "
            f"{1e3 * dl['assumed_modes_seconds']:.2f} ms, max error "
            f"{dl['assumed_modes_max_rel_error']:.1e} | "
            f"{dl['assumed_modes_seconds'] / dl['new_system_seconds']:.3g}× |"
        )
    if mo.get("mp_rel_error"):
        errs = ", ".join(
            f"mode {k}: {e:.1e}" if e else f"mode {k}: 0 (the same double)"
            for k, e in mo["mp_rel_error"].items()
        )
        lines.append(f"| 2. accuracy of those frequencies against mpmath roots | {errs} | | |")
    for row in mo["fem"]:
        lines.append(
            f"| 2. first {mo['fem_modes']} frequencies | exact: "
            f"{1e3 * mo['exact_seconds_fem_modes']:.1f} ms | FEM E={row['elements']}:"
            f" {1e3 * row['seconds']:.0f} ms, max error {row['max_rel_error']:.1e} (mode 1:"
            f" {row['rel_error_mode1']:.1e}) | "
            f"{row['seconds'] / mo['exact_seconds_fem_modes']:.3g}× |"
        )
    for n, t in res["assumed_modes"].items():
        if not n.isdigit():  # the floors ("20_eigh", "20_svd") and the errors
            continue
        fl = res["assumed_modes"][f"{n}_eigh"]
        svd = res["assumed_modes"].get(f"{n}_svd")
        lines.append(
            f"| 3. assumed modes N={n}: assembly + eigen | {1e3 * t:.1f} ms (floor: "
            f"`scipy.linalg.eigh` of its K, M alone, {1e3 * fl:.2f} ms"
            + (
                f"; the values-only SVD of G R⁻¹ its square-root form takes instead, for mode "
                f"1's accuracy, {1e3 * svd:.2f} ms: {t / svd:.3g}×"
                if svd
                else ""
            )
            + f"; its first frequencies' largest error against exact: "
            f"{res['assumed_modes']['errors'][n]:.1e}) | | "
            + (
                f"{t / svd:.3g}× floor (the SVD; {t / fl:.3g}× eigh) |"
                if svd
                else f"{t / fl:.3g}× floor |"
            )
        )
    bt = res["blas_threads"]
    if bt.get("available"):
        lines.append(
            f"| 3b. assumed modes N=20 + FE E=100 frequencies, one other core busy |"
            f" one BLAS thread (`flexhub.lti.blas`): {1e3 * bt['busy_one']:.1f} ms"
            " (without the busy process:"
            f" {1e3 * bt['idle_one']:.1f} ms) | default"
            f" {'/'.join(map(str, bt['default_threads']))} threads:"
            f" {1e3 * bt['busy_default']:.1f} ms (without: {1e3 * bt['idle_default']:.1f} ms) |"
            f" {bt['busy_default'] / bt['busy_one']:.3g}× |"
        )
    pp = res["paper_seconds"]
    lines.append(
        f"| 4. `flexhub paper` end to end | {pp['default']:.2f} s (figures in {pp['processes']}"
        f" processes; floor: matplotlib drawing the figures alone, {pp['drawing']:.2f} s in one"
        f" process, {pp['drawing'] / pp['processes']:.2f} s shared) | all in one process:"
        f" {pp['serial']:.2f} s | {pp['default'] / (pp['drawing'] / pp['processes']):.3g}× floor"
        " |"
    )
    d = res["deflection"]
    lines.append(
        f"| 5. deflection, {d['positions']} x × {d['frequencies']} ω | "
        f"{d['seconds']:.3f} s ({d['points_per_s']:.3g} points/s; floor: the basis "
        f"exponentials at every point, {d['floor_seconds']:.3f} s) | | "
        f"{d['seconds'] / d['floor_seconds']:.3g}× floor |"
    )
    lines.append(
        f"| 5. slope, same grid | {d['slope_seconds']:.3f} s | | "
        f"{d['slope_seconds'] / d['floor_seconds']:.3g}× floor |"
    )
    for sc in d["scaling"]:
        lines.append(
            f"| 5. deflection, {sc['points']:.0e} points (same x) | {sc['ns_per_point']:.0f} ns a"
            f" point ({1e9 * d['seconds'] / (d['positions'] * d['frequencies']):.0f} ns at"
            f" {d['positions'] * d['frequencies']:.0e}) | | {sc['ratio']:.3g}× floor |"
        )
    lines.append(
        f"| 5. bending moment, same grid | {d['moment_seconds']:.3f} s (deflection agrees with "
        f"the complex 5×5 route to {d['agreement_with_complex_route']:.1e} of its largest) | | "
        f"{d['moment_seconds'] / d['floor_seconds']:.3g}× floor |"
    )
    lines.append(
        f"| 5. tip deflection alone (one x), per ω | {d['tip_frf_ns_per_frequency']:.0f} ns "
        f"(θ/u on the same ω: {d['hub_angle_ns_per_frequency']:.0f} ns) | | "
        f"{d['tip_frf_ns_per_frequency'] / d['hub_angle_ns_per_frequency']:.2g}× θ/u |"
    )
    ft = res["fe_transfer"]
    lines.append(
        f"| 5b. FE θ/u at E = {ft['elements']}, per frequency (banded arrow solve) | "
        f"{1e3 * ft['banded_seconds']:.1f} ms (error vs exact {ft['max_error_vs_exact']:.1e}; "
        f"floor: LAPACK's banded LU of the same band and one solve, "
        f"{1e3 * ft['band_floor_seconds']:.1f} ms: "
        f"{ft['banded_seconds'] / ft['band_floor_seconds']:.2f}×) | "
        f"scipy sparse LU of the same system: {1e3 * ft['lu_seconds']:.0f} ms | "
        f"{ft['lu_seconds'] / ft['banded_seconds']:.3g}× |"
    )
    fb = res["feedback"]
    lines.append(
        f"| 6. first {fb['poles']} exact closed-loop poles, PD, certified | "
        f"{1e3 * fb['exact_seconds']:.1f} ms ({fb['zeros_counted']} zeros counted, "
        f"{fb['contour_points']} contour points) | `numpy.linalg.eigvals`, FE E="
        f"{fb['fe_elements']} closed loop ({fb['fe_states']} states): "
        f"{1e3 * fb['fe_eigvals_seconds']:.1f} ms, max error {fb['fe_max_rel_error']:.1e} | "
        f"{fb['fe_eigvals_seconds'] / fb['exact_seconds']:.3g}× |"
    )
    lines.append(
        f"| 6. margins on the exact loop gain (21 crossovers to 10 modes) | "
        f"{1e3 * fb['margins_seconds']:.1f} ms | | |"
    )
    tr = res["time"]
    lines.append(
        f"| 7. bang-bang slew, {tr['time_points']} t × 3 outputs, {tr['modes']} exact modes | "
        f"{1e3 * tr['exact_seconds']:.0f} ms (floor, the imaginary parts of the 3·N·T terms "
        f"W e^{{λt}}, 2 real multiply-adds each, as one real matrix product: "
        f"{1e3 * tr['floor_seconds']:.1f} ms; one complex exp per mode and "
        f"time: {1e3 * tr['exp_grid_seconds']:.0f} ms) | | "
        f"{tr['exact_seconds'] / tr['floor_seconds']:.2g}× floor |"
    )
    lines.append(
        f"| 7. same slew, {tr['modes_ctrl']}-mode model, same grid | "
        f"{1e3 * tr['ours_seconds_same_model']:.0f} ms | python-control `forced_response`: "
        f"{1e3 * tr['control_seconds']:.0f} ms, hub error {tr['control_hub_error_rad']:.1e} rad "
        f"(linear interpolation across the jumps) | "
        f"{tr['control_seconds'] / tr['ours_seconds_same_model']:.3g}× |"
    )
    lines.append(
        f"| 7. same, scipy.signal | | `scipy.signal.lsim`: {1e3 * tr['lsim_seconds']:.0f} ms, "
        f"hub error {tr['lsim_hub_error_rad']:.1e} rad | "
        f"{tr['lsim_seconds'] / tr['ours_seconds_same_model']:.3g}× |"
    )
    sw = res["sweep"]
    lines.append(
        f"| 8. first 5 frequencies on a {sw['grid']} × {sw['grid']} grid (`flexhub.sweep`) | "
        f"{sw['sweep_seconds']:.2f} s | Python loop over `replace(...)`: "
        f"{sw['loop_seconds']:.2f} s | {sw['loop_seconds'] / sw['sweep_seconds']:.3g}× |"
    )
    if sw.get("dask_seconds") is not None:
        lines.append(
            f"| 8. damped poles, {sw['dask_points']} systems, local Dask cluster (2 workers) | "
            f"{sw['dask_seconds']:.2f} s (+ {sw['dask_cluster_start_seconds']:.1f} s to start "
            f"the cluster) | serial: {sw['serial_damped_seconds']:.2f} s | "
            f"{sw['serial_damped_seconds'] / sw['dask_seconds']:.3g}× |"
        )
    im = res["import"]
    lines.append(
        f"| 9. `import flexhub`, new interpreter | {1e3 * im['flexhub']:.0f} ms (floor: the"
        f" interpreter alone, {1e3 * im['python']:.0f} ms); with its first `ExactModel`:"
        f" {1e3 * im['first_model']:.0f} ms (numpy alone: {1e3 * im['numpy']:.0f} ms) | |"
        f" {(im['flexhub'] - im['python']) * 1e3:.0f} ms over the interpreter |"
    )
    lines += [
        "",
        f"Closed-loop poles: {fb['ratio_to_one_evaluation']:.0f}× the cost of one evaluation "
        f"of log F at the {fb['poles']} poles (the floor of any method that evaluates F: "
        "secant steps plus the argument-principle contour).",
        f"Accuracy of the 20-mode assumed-modes model against exact on grid 1: median relative "
        f"error {f['assumed_modes_rel_error_median']:.1e}, max {f['assumed_modes_rel_error_max']:.1e}.",  # noqa: E501
        "Each floor is measured in the same run, on the same arrays: what the path cannot "
        "avoid computing (numpy's own transcendental calls, one evaluation of the "
        "characteristic functions, LAPACK's eigen-solution, one matrix product).",
        "",
    ]
    return "\n".join(lines)


def bench_sweep(sizes: dict[str, int], repeat: int) -> dict[str, Any]:
    """8. First 5 frequencies over a k × k grid: vectorised sweep against the Python loop."""
    k = sizes["sweep_grid"]
    system = HubBeam.paper()
    grid = {"tip_mass": np.linspace(0.0, 1.0, k), "length": np.linspace(2.0, 8.0, k)}
    flexhub.sweep(system, {"tip_mass": [0.1]}, n_modes=5)  # import xarray before timing

    def loop() -> Any:
        return [
            ExactModel(system.replace(tip_mass=m, length=L)).natural_frequencies(5)
            for m in grid["tip_mass"]
            for L in grid["length"]
        ]

    t_sweep = timeit(lambda: flexhub.sweep(system, grid, n_modes=5), repeat)
    t_loop = timeit(loop, max(1, repeat // 3))
    res: dict[str, Any] = {"grid": k, "sweep_seconds": t_sweep, "loop_seconds": t_loop}
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        res["dask_seconds"] = None
        return res
    small = {"tip_mass": np.linspace(0.0, 1.0, sizes["sweep_dask"]), "hub_viscous": [0.0, 1.0]}
    t0 = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            t_start = time.perf_counter() - t0
            ex = client.get_executor()
            t_dask = timeit(
                lambda: flexhub.sweep(system, small, quantities=["poles"], n_modes=3, executor=ex),
                1,
            )
    t_serial = timeit(lambda: flexhub.sweep(system, small, quantities=["poles"], n_modes=3), 1)
    res.update(
        dask_points=2 * sizes["sweep_dask"],
        dask_seconds=t_dask,
        dask_cluster_start_seconds=t_start,
        serial_damped_seconds=t_serial,
    )
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    ap.add_argument("--smoke", action="store_true", help="tiny sizes (CI)")
    ap.add_argument("--out", default=str(HERE), help="folder for results.json / results.md")
    args = ap.parse_args(argv)
    sizes = SMOKE if args.smoke else FULL
    repeat = 3 if args.smoke else 7
    res: dict[str, Any] = {"machine": machine(), "smoke": args.smoke, "sizes": sizes}
    steps: list[tuple[str, Callable[[], Any]]] = [
        ("frf", lambda: bench_frf(sizes, repeat)),
        ("modes", lambda: bench_modes(sizes, repeat)),
        ("assumed_modes", lambda: bench_assumed_modes(sizes, repeat)),
        ("blas_threads", lambda: bench_blas_threads(repeat)),
        ("paper_seconds", lambda: bench_paper(1 if args.smoke else 3)),
        ("deflection", lambda: bench_deflection(sizes, repeat)),
        ("fe_transfer", lambda: bench_fe_transfer(sizes, repeat)),
        ("feedback", lambda: bench_feedback(sizes, repeat)),
        ("time", lambda: bench_time(sizes, repeat)),
        ("sweep", lambda: bench_sweep(sizes, repeat)),
        ("import", lambda: bench_import(repeat)),
    ]
    for key, func in steps:
        print(f"running {key} ...", file=sys.stderr, flush=True)
        res[key] = func()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(res, indent=1) + "\n")
    md = markdown(res)
    (out / "results.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
