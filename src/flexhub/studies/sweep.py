"""Design studies: parameter sweeps, sensitivities and uncertainty, serial or on an executor.

Container
---------
Results are an :class:`xarray.Dataset` (the labelled container of this field's ecosystem):
one dimension per varied field (grid) or a ``point`` dimension (list or random sample), a
``mode`` dimension for per-mode quantities, the varied fields as coordinates, units in
``attrs``. ``to_dataframe()``/CSV, ``to_netcdf()`` (scipy's netCDF3 engine is enough) and
JSON via ``to_dict()`` come with it. xarray is the optional extra ``flexhub[sweep]``.

Speed
-----
The natural frequencies of many systems are found together: the Wittrick–Williams count and
the bracket refinement of :mod:`flexhub.exact.modes` are array code, so all systems share one
λ grid, one count per grid point and one vectorised Illinois refinement per mode (a system
whose grid cell holds two roots falls back to the one-system routine). Other quantities are
computed system by system, in chunks handed to ``executor`` (any
:class:`concurrent.futures.Executor`; a ``dask.distributed`` client's ``get_executor()``
runs them on a cluster).

Sensitivities and uncertainty
-----------------------------
The derivatives are in :mod:`flexhub.studies.sensitivity`; :func:`uncertainty` puts them
beside a Monte Carlo run of :func:`sweep`.
"""

from __future__ import annotations

import itertools
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exact.functions import characteristic_one
from ..exact.modes import count_below, natural_lambdas
from ..exact.transfer import ExactModel
from ..feedback.controllers import ControllerLike, as_controller
from ..lti.profiles import rest_to_rest
from ..lti.roots import refine_brackets
from ..model import Hub, check_count, check_hub
from ..system import FIELD_NAMES, HubBeam, check_scales
from .sensitivity import (
    CONTINUOUS,
    SMOOTH,
    closed_loop_sensitivities,
    frequency_sensitivities,
)

FArray = NDArray[np.float64]

#: Fields a sweep may vary: every numeric field of HubBeam.
FIELDS = FIELD_NAMES


def _xarray() -> Any:
    try:
        import xarray
    except ImportError:  # pragma: no cover - exercised only without the extra
        raise ImportError("sweeps return an xarray.Dataset: pip install 'flexhub[sweep]'") from None
    return xarray


# ---------------------------------------------------------------------- many frequencies at once
def frequencies_many(systems: Sequence[HubBeam], n: int, hub: Hub = "free") -> FArray:
    """The first n undamped natural frequencies (rad/s) of each system; shape (S, n).

    Vectorised over systems (module docstring); certified by the same Wittrick–Williams count
    as :meth:`ExactModel.natural_frequencies`, which it agrees with to the last bits.

    Parameters
    ----------
    systems
        Single-appendage systems (several appendages: use the one-system route).
    n
        Modes per system (≥ 1).
    hub
        ``"free"`` or ``"clamped"``.
    """
    dims = np.array([s.dimensionless for s in systems]).reshape(-1, 4)  # (S, 4)
    wref = np.array([s.frequency_scale for s in systems])
    return frequencies_from_ratios(dims, wref, n, hub)


def frequencies_from_ratios(dims: FArray, wref: FArray, n: int, hub: Hub = "free") -> FArray:
    """:func:`frequencies_many` from the ratios ``(S, 4)`` and frequency scales ``(S,)``.

    Parameters
    ----------
    dims
        ``HubBeam.dimensionless`` of each system, shape (S, 4).
    wref
        ``HubBeam.frequency_scale`` of each system (rad/s), shape (S,).
    n
        Modes per system (≥ 1).
    hub
        ``"free"`` or ``"clamped"``.
    """
    n, hub = check_count(n), check_hub(hub)
    S = dims.shape[0]
    if S == 0:
        return np.zeros((0, n))
    step = np.pi / 2
    hi = np.full(S, (n + 2) * np.pi)
    d4 = [dims[:, j] for j in range(4)]
    for _ in range(60):  # widen until every system has n roots below hi
        top = count_below(tuple(d4), hi, hub)  # type: ignore[arg-type]
        short = top < n
        if not short.any():
            break
        hi = np.where(short, hi * 1.5, hi)
    m = int(np.ceil(hi.max() / step)) + 1
    grid = np.linspace(0.0, 1.0, m)[None, :] * hi[:, None]  # (S, m), one row per system
    # the certificate of natural_lambdas, row by row: as many sign changes of Δ below hi as
    # the count J(hi) says there are roots, so each such cell holds exactly one
    g = characteristic_one(grid, tuple(d[:, None] for d in d4), hub)
    sg = np.sign(g)
    change = sg[:, :-1] * sg[:, 1:] < 0
    k = np.cumsum(change, axis=1) - 1  # which root a cell holds
    ok = (change.sum(axis=1) == top) & np.all(sg != 0, axis=1)
    lam = np.full((S, n), np.nan)
    row, col = np.nonzero(change & (k < n) & ok[:, None])
    if row.size:
        lo, up = grid[row, col], grid[row, col + 1]
        dd = tuple(dims[row, j] for j in range(4))
        lam[row, k[row, col]] = refine_brackets(
            lambda x, i: characteristic_one(x, tuple(v[i] for v in dd), hub),
            lo,
            up,
            indexed=True,
            values=(g[row, col], g[row, col + 1]),
        )
    fallback = np.flatnonzero(~ok)
    for i in fallback.tolist():
        lam[i] = natural_lambdas(tuple(dims[i]), n, hub)
    return wref[:, None] * lam**2


# ---------------------------------------------------------------------- the sweep
@dataclass(frozen=True)
class Quantity:
    """One thing computed at every point of a sweep.

    Parameters
    ----------
    name
        Variable name in the result.
    compute
        ``compute(system) -> array`` (one system); per-mode quantities return shape (n,).
    dims
        Extra dimensions of its result (``("mode",)`` or ``()``).
    units
        Units, for ``attrs``.
    """

    name: str
    compute: Callable[[HubBeam], Any]
    dims: tuple[str, ...] = ()
    units: str = ""


@dataclass(frozen=True)
class _Standard:
    """A named quantity as a picklable callable (executors send it to other processes)."""

    name: str
    n: int
    law: Any = None
    s: complex | None = None
    slew: tuple[str, float, float] | None = None

    def __call__(self, sy: HubBeam) -> Any:
        name, n = self.name, self.n
        if name.startswith("slew_"):
            return self._slew(sy)
        if name in ("omega", "omega_clamped"):
            hub: Hub = "free" if name == "omega" else "clamped"
            return ExactModel(sy.undamped()).natural_frequencies(n, hub)
        if name == "poles":
            return ExactModel(sy).poles(n)
        if name == "damping_ratio":
            return ExactModel(sy).pole_table(n).damping_ratio
        if name == "hub_angle_at_s":
            return ExactModel(sy).hub_angle(complex(self.s))  # type: ignore[arg-type]
        loop = ExactModel(sy).closed_loop(self.law)
        if name == "closed_loop_poles":
            return loop.poles(n)
        if name == "closed_loop_damping":
            return loop.damping(n).damping_ratio
        m = loop.margins()
        return 20.0 * np.log10(m.gain_margin) if name == "gain_margin_db" else m.phase_margin

    def _slew(self, sy: HubBeam) -> Any:
        """A rest-to-rest slew sized on this system's rigid body, open loop, from rest."""
        assert self.slew is not None
        kind, angle, duration = self.slew
        profile = rest_to_rest(kind, angle, duration, sy.total_inertia)
        t = np.linspace(0.0, 1.5 * duration, 1501)
        r = ExactModel(sy).forced_response(t, profile, ("moment@0",))
        if self.name == "slew_peak_root_moment":
            return np.max(np.abs(r["moment@0"]))
        return r.residual_energy


_UNITS = {
    "omega": ("rad/s", True),
    "omega_clamped": ("rad/s", True),
    "poles": ("rad/s", True),
    "damping_ratio": ("", True),
    "closed_loop_poles": ("rad/s", True),
    "closed_loop_damping": ("", True),
    "gain_margin_db": ("dB", False),
    "phase_margin_deg": ("deg", False),
    "hub_angle_at_s": ("rad per unit torque", False),
    "slew_peak_root_moment": ("torque", False),
    "slew_residual_energy": ("energy", False),
}


def standard_quantities(
    names: Iterable[str],
    n_modes: int = 5,
    controller: ControllerLike | None = None,
    s: complex | None = None,
    slew: tuple[str, float, float] | None = None,
) -> list[Quantity]:
    """Quantities by name.

    ``"omega"`` / ``"omega_clamped"`` (undamped frequencies, (mode,)), ``"poles"`` (damped
    poles, complex, (mode,)), ``"damping_ratio"`` ((mode,)), ``"closed_loop_poles"`` and
    ``"closed_loop_damping"`` (need ``controller``; (mode,)), ``"gain_margin_db"``,
    ``"phase_margin_deg"`` (need ``controller``), ``"hub_angle_at_s"`` (needs ``s``),
    ``"slew_peak_root_moment"`` and ``"slew_residual_energy"`` (need ``slew``: an open-loop
    rest-to-rest slew sized on each system's rigid body, over 1.5 times its duration).

    Parameters
    ----------
    names
        Quantity names (above).
    n_modes
        Modes or poles per point.
    controller
        A control law for the closed-loop quantities (hub angle and rate sensed).
    s
        The Laplace variable for ``"hub_angle_at_s"`` (rad/s).
    slew
        ``(profile, angle, duration)``, e.g. ``("bang-bang", 1.0, 10.0)``, for the slew
        quantities (see :func:`flexhub.rest_to_rest`).
    """
    n = check_count(n_modes, "n_modes")
    law = as_controller(controller) if controller is not None else None
    out: list[Quantity] = []
    for name in names:
        if name not in _UNITS:
            raise ValueError(f"unknown quantity {name!r}: choose from {', '.join(_UNITS)}")
        needs_law = name.startswith("closed_loop") or name.endswith(("_db", "_deg"))
        if needs_law and law is None:
            raise ValueError(f"quantity {name!r} needs a controller (controller=PD(...))")
        if name == "hub_angle_at_s" and s is None:
            raise ValueError("quantity 'hub_angle_at_s' needs s (rad/s)")
        if name.startswith("slew_") and slew is None:
            raise ValueError(f"quantity {name!r} needs slew=(profile, angle, duration)")
        units, per_mode = _UNITS[name]
        fn = _Standard(name, n, law, None if s is None else complex(s), slew)
        out.append(Quantity(name, fn, ("mode",) if per_mode else (), units))
    return out


def _run_chunk(systems: list[HubBeam], quantities: list[Quantity]) -> list[list[Any]]:
    return [[np.asarray(q.compute(s)) for q in quantities] for s in systems]


def sweep(
    base: HubBeam,
    vary: Mapping[str, ArrayLike] | None = None,
    points: Sequence[Mapping[str, float]] | None = None,
    quantities: Sequence[str | Quantity] = ("omega",),
    n_modes: int = 5,
    controller: ControllerLike | None = None,
    s: complex | None = None,
    slew: tuple[str, float, float] | None = None,
    executor: Executor | None = None,
    chunk: int = 16,
    progress: bool = False,
) -> Any:
    """Compute quantities over a grid (``vary``) or a list (``points``) of systems.

    Parameters
    ----------
    base
        The system every point starts from.
    vary
        ``{field: values}``: the outer product of the values (one dimension per field).
    points
        Instead of a grid, a list of ``{field: value}`` (a ``point`` dimension), e.g. a random
        sample (see :func:`uncertainty`).
    quantities
        Names (see :func:`standard_quantities`) or :class:`Quantity` objects.
    n_modes
        Modes or poles per point.
    controller
        The control law for closed-loop quantities.
    s
        The Laplace variable for ``"hub_angle_at_s"``.
    slew
        ``(profile, angle, duration)`` for the slew quantities.
    executor
        A :class:`concurrent.futures.Executor` (threads, processes, or a
        ``dask.distributed.Client(...).get_executor()``); ``None`` runs serially. The
        frequencies of single-appendage systems are always vectorised in this process.
    chunk
        Systems per task handed to the executor.
    progress
        Show a progress bar (tqdm, where installed) when the sweep takes over a second.

    Returns
    -------
    xarray.Dataset
        The quantities, the varied fields as coordinates, units in ``attrs``.

    Examples
    --------
    >>> from flexhub import HubBeam, sweep
    >>> ds = sweep(HubBeam.paper(), {"tip_mass": [0.0, 0.1569]}, quantities=["omega"],
    ...            n_modes=2)
    >>> ds["omega"].shape, round(float(ds["omega"][1, 0]), 4)
    ((2, 2), 5.5313)
    """
    xr = _xarray()
    if (vary is None) == (points is None):
        raise ValueError("give exactly one of vary={field: values} or points=[{field: v}, ...]")
    if vary is not None:
        names = list(vary)
        axes = [np.asarray(vary[f]) for f in names]
        for f, a in zip(names, axes, strict=True):
            if f not in FIELDS:
                raise ValueError(f"cannot vary {f!r}: choose from {', '.join(FIELDS)}")
            if a.ndim != 1 or a.size == 0:
                raise ValueError(f"vary[{f!r}] must be a non-empty 1-D list of values")
        combos = [dict(zip(names, vals, strict=True)) for vals in itertools.product(*axes)]
        shape = tuple(a.size for a in axes)
        dims: tuple[str, ...] = tuple(names)
        coords: dict[str, Any] = {f: a for f, a in zip(names, axes, strict=True)}
    else:
        assert points is not None
        combos = [dict(p) for p in points]
        if not combos:
            raise ValueError("points must hold at least one point")
        for p in combos:
            for f in p:
                if f not in FIELDS:
                    raise ValueError(f"cannot vary {f!r}: choose from {', '.join(FIELDS)}")
        shape = (len(combos),)
        dims = ("point",)
        keys = sorted({f for p in combos for f in p})
        coords = {
            f: ("point", np.array([p.get(f, getattr(base, f)) for p in combos])) for f in keys
        }
    # validate every value of every field before any work (a bad value names its field),
    # then every combination's derived scales through the same checks, vectorised
    for f in {f for c in combos for f in c}:
        for v in np.unique([c[f] for c in combos if f in c]):
            base.replace(**_typed({f: v}))
    table = {f: np.array([c.get(f, getattr(base, f)) for c in combos], dtype=float) for f in FIELDS}
    dims_all, wref_all = check_scales(table)
    qs = [q if isinstance(q, Quantity) else None for q in quantities]
    named = [q for q in quantities if not isinstance(q, Quantity)]
    std = iter(standard_quantities(named, n_modes, controller, s, slew))
    qlist = [q if q is not None else next(std) for q in qs]
    results: dict[str, Any] = {}
    fast = [q for q in qlist if q.name in ("omega", "omega_clamped")]
    slow = [q for q in qlist if q not in fast]
    single = bool(np.all(table["appendages"] == 1))
    for q in fast:
        if single:
            hub: Hub = "free" if q.name == "omega" else "clamped"
            results[q.name] = frequencies_from_ratios(dims_all, wref_all, n_modes, hub)
        else:
            slow.append(q)
    if slow:
        systems = [base.replace(**_typed(c)) for c in combos]
        per = _compute(systems, slow, executor, chunk, progress)
        for j, q in enumerate(slow):
            results[q.name] = np.stack([np.asarray(r[j]) for r in per])
    data = {}
    for q in qlist:
        arr = results[q.name]
        data[q.name] = (dims + q.dims, arr.reshape(shape + arr.shape[1:]), {"units": q.units})
    ds = xr.Dataset(data, coords=coords)
    if any(d == "mode" for q in qlist for d in q.dims):
        ds = ds.assign_coords(mode=np.arange(1, n_modes + 1))
    ds.attrs["base_system"] = repr(base)
    ds.attrs["units"] = base.units
    return ds


def _typed(c: Mapping[str, Any]) -> dict[str, Any]:
    return {k: (int(v) if k == "appendages" else float(v)) for k, v in c.items()}


def _compute(
    systems: list[HubBeam],
    quantities: list[Quantity],
    executor: Executor | None,
    chunk: int,
    progress: bool,
) -> list[list[Any]]:
    chunks = [systems[i : i + chunk] for i in range(0, len(systems), chunk)]
    bar = progress_bar(len(chunks), "flexhub sweep", "chunk") if progress else None
    out: list[list[Any]] = []
    try:
        if executor is None:
            for c in chunks:
                out += _run_chunk(c, quantities)
                if bar is not None:
                    bar.update(1)
        else:
            futures = [executor.submit(_run_chunk, c, quantities) for c in chunks]
            for f in futures:
                out += f.result()
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return out


def progress_bar(total: int, desc: str, unit: str, leave: bool = True) -> Any:
    """A tqdm bar on stderr that shows only once a run has taken a second (None without tqdm)."""
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm(total=total, unit=unit, delay=1.0, desc=desc, leave=leave, file=sys.stderr)


# ---------------------------------------------------------------------- uncertainty
def uncertainty(
    base: HubBeam,
    distributions: Mapping[str, tuple[str, float, float]],
    n_samples: int = 200,
    n_modes: int = 3,
    seed: int = 0,
    executor: Executor | None = None,
    quantity: str = "omega",
    controller: ControllerLike | None = None,
) -> Any:
    """Distribution of the first frequencies, or of the closed-loop damping, under uncertainty.

    Monte Carlo through :func:`sweep` beside the first-order (sensitivity) estimate
    ``σ_k² = Σ_p (∂q_k/∂p)² σ_p²`` and ``mean ≈ q_k(nominal)``. For ``"omega"`` the
    derivatives are :func:`~flexhub.studies.sensitivity.frequency_sensitivities`; for
    ``"closed_loop_damping"`` (ζ = −Re s/|s| of the first closed-loop poles) they follow from
    :func:`~flexhub.studies.sensitivity.closed_loop_sensitivities` by
    ``dζ = −(|s|² Re ds − Re s · Re(s̄ ds))/|s|³``.

    Parameters
    ----------
    base
        The nominal system (its values are the means of normal fields).
    distributions
        ``{field: ("normal", mean, sd)}`` or ``{field: ("uniform", low, high)}``.
    n_samples
        Monte Carlo samples.
    n_modes
        Frequencies (or closed-loop poles) per sample.
    seed
        Seed of the random generator (numpy's default generator).
    executor
        As in :func:`sweep`.
    quantity
        ``"omega"`` (free-hub natural frequencies, rad/s) or ``"closed_loop_damping"``
        (needs ``controller``; hub angle and rate sensed).
    controller
        The control law for ``"closed_loop_damping"``.

    Returns
    -------
    xarray.Dataset
        ``quantity`` over ``(point, mode)`` with the sampled fields as coordinates, and
        ``mc_mean``, ``mc_std``, ``linear_mean``, ``linear_std`` over ``mode``.
    """
    if quantity not in ("omega", "closed_loop_damping"):
        raise ValueError(f"quantity must be 'omega' or 'closed_loop_damping', got {quantity!r}")
    if quantity == "closed_loop_damping" and controller is None:
        raise ValueError("quantity 'closed_loop_damping' needs a controller (controller=PD(...))")
    rng = np.random.default_rng(seed)
    n = check_count(n_samples, "n_samples")
    draws: dict[str, FArray] = {}
    sd: dict[str, float] = {}
    centre: dict[str, float] = {}
    allowed = SMOOTH if quantity == "omega" else CONTINUOUS
    for f, spec in distributions.items():
        if f not in allowed:
            raise ValueError(f"uncertain field {f!r} must be one of {', '.join(allowed)}")
        kind, a, b = spec
        if kind == "normal":
            if not b >= 0:
                raise ValueError(f"{f}: the standard deviation must be >= 0, got {b!r}")
            draws[f], sd[f], centre[f] = rng.normal(a, b, n), float(b), float(a)
        elif kind == "uniform":
            if not b > a:
                raise ValueError(f"{f}: uniform needs low < high, got {a!r}, {b!r}")
            draws[f], sd[f] = rng.uniform(a, b, n), float((b - a) / np.sqrt(12.0))
            centre[f] = 0.5 * (a + b)
        else:
            raise ValueError(f"{f}: distribution must be 'normal' or 'uniform', got {kind!r}")
    points = [{f: float(draws[f][i]) for f in draws} for i in range(n)]
    ds = sweep(
        base,
        points=points,
        quantities=[quantity],
        n_modes=n_modes,
        executor=executor,
        controller=controller,
    )
    nominal = base.replace(**centre)
    names = list(draws)
    if quantity == "omega":
        sens = frequency_sensitivities(nominal, n_modes)[:, [SMOOTH.index(f) for f in names]]
        q0 = ExactModel(nominal).natural_frequencies(n_modes)
        units = "rad/s"
    else:
        assert controller is not None
        s0, ds_dp = closed_loop_sensitivities(nominal, controller, n_modes, fields=tuple(names))
        a0 = np.abs(s0)[:, None]
        sens = -(a0**2 * ds_dp.real - s0.real[:, None] * (np.conj(s0)[:, None] * ds_dp).real)
        sens = sens / a0**3
        q0 = -s0.real / np.abs(s0)
        units = ""
    var = np.sum((sens * np.array([sd[f] for f in names])[None, :]) ** 2, axis=1)
    ds["mc_mean"] = ("mode", ds[quantity].mean("point").values, {"units": units})
    ds["mc_std"] = ("mode", ds[quantity].std("point", ddof=1).values, {"units": units})
    ds["linear_mean"] = ("mode", q0, {"units": units})
    ds["linear_std"] = ("mode", np.sqrt(var), {"units": units})
    return ds
