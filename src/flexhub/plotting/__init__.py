"""Figures (matplotlib, imported only here). Each function returns ``(figure, axes, lines)``.

Computing and drawing are separate: pass results computed by the numerical core, e.g. a list
of :class:`~flexhub.FrequencyResponse` to :func:`bode_plot`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..exact.gss import PaperCheck
from ..lti.frequency_response import FrequencyResponse
from ..studies.convergence import METHODS, ConvergenceResult

_STYLES = {
    "exact": {"color": "k", "lw": 1.8, "ls": "-"},
    "assumed": {"color": "tab:red", "lw": 1.2, "ls": "--"},
    "finite": {"color": "tab:blue", "lw": 1.2, "ls": ":"},
}


def _figure(nrows: int, ncols: int, axes: Any = None, **kw: Any) -> tuple[Any, Any]:
    """A new figure with an (nrows, ncols) array of axes, or the figure of the given axes.

    The backend is the user's: this library never calls ``matplotlib.use``.
    """
    if axes is not None:
        ax = np.asarray(axes, dtype=object).reshape(nrows, ncols)
        return ax[0, 0].figure, ax
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, ax


def _style(name: str) -> dict[str, Any]:
    for key, st in _STYLES.items():
        if name.startswith(key):
            return st
    return {}


def bode_plot(
    columns: Sequence[Sequence[FrequencyResponse]],
    titles: Sequence[str] = (),
    units: Sequence[str] = (),
    suptitle: str = "",
    markers: Sequence[float] = (),
    axes: Any = None,
    **line_kw: Any,
) -> tuple[Any, Any, list[Any]]:
    """Magnitude (dB) and phase (deg) against ω (rad/s), one column per output.

    Parameters
    ----------
    columns
        One list of :class:`~flexhub.FrequencyResponse` per column (output).
    titles, units
        Column titles and the units of each column's response (for the dB label).
    suptitle
        Figure title.
    markers
        Frequencies (rad/s) drawn as faint vertical lines, e.g. the exact natural frequencies.
    axes
        A (2, ncols) array of axes to draw on; ``None`` makes a new figure.
    **line_kw
        Passed to every ``Axes.plot`` call (after each model's default style).

    Returns
    -------
    figure, axes, lines
    """
    fig, axes = _figure(2, len(columns), axes, figsize=(6.2 * len(columns), 6.4), sharex="col")
    lines = []
    for j, responses in enumerate(columns):
        ax_m, ax_p = axes[0, j], axes[1, j]
        w = responses[0].omega
        logx = w.min() > 0 and w.max() / w.min() > 3.0  # narrow bands read better linear
        for fr in responses:
            st = {**_style(fr.model), "label": fr.model, **line_kw}
            lines += ax_m.plot(fr.omega, fr.magnitude_db, **st)
            lines += ax_p.plot(fr.omega, fr.phase_unwrapped_deg, **st)
        if logx:
            ax_m.set_xscale("log")
            ax_p.set_xscale("log")
        for wk in markers:
            if w.min() <= wk <= w.max():
                ax_m.axvline(wk, color="0.6", lw=0.6, ls="-", zorder=0)
        unit = units[j] if j < len(units) else responses[0].units
        ax_m.set_ylabel(f"magnitude (dB re 1 {unit})" if unit else "magnitude (dB)")
        ax_p.set_ylabel("phase (deg)")
        ax_p.set_xlabel("ω (rad/s)")
        ax_m.set_title(titles[j] if j < len(titles) else responses[0].output)
        ax_m.grid(True, which="both", alpha=0.3)
        ax_p.grid(True, which="both", alpha=0.3)
        ax_m.legend(fontsize=8, loc="best")
    if suptitle:
        fig.suptitle(suptitle)
    fig.tight_layout()
    return fig, axes, lines


def z3_plot(
    check: PaperCheck,
    seed: np.ndarray | None = None,
    title: str = "",
    length_unit: str = "ft",
    ax: Any = None,
) -> tuple[Any, Any, list[Any]]:
    """Fig. 2: z₃(x) from the GSS closed form and from RK45 (and the printed form).

    ``ax``: the axes to draw on (``None``: a new figure). Returns ``(figure, axes, lines)``.
    """
    fig, axes = _figure(1, 1, ax, figsize=(6.4, 4.2))
    ax = axes[0, 0]
    lines = ax.plot(check.x, check.closed_form.real, "k-", lw=2, label="GSS closed form")
    lines += ax.plot(
        check.x[::8],
        check.integrated.real[::8],
        "o",
        mfc="none",
        color="tab:orange",
        label="RK45 integration",
    )
    if seed is not None:
        lines += ax.plot(
            check.x,
            np.real(seed),
            "--",
            color="tab:red",
            label="closed form with printed Re{cos σx}",
        )
    ax.set_xlabel(f"x ({length_unit})")
    ax.set_ylabel(f"z₃ = ȳ(x) ({length_unit})")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig, axes, lines


def error_plot(
    checks: dict[str, PaperCheck],
    labels: dict[str, str],
    length_unit: str = "ft",
    ax: Any = None,
) -> tuple[Any, Any, list[Any]]:
    """Fig. 3: |closed form − RK45| of z₃ along the beam, log scale (``ax`` as z3_plot)."""
    fig, axes = _figure(1, 1, ax, figsize=(6.4, 4.2))
    ax = axes[0, 0]
    lines = []
    for key, chk in checks.items():
        ok = chk.error > 0  # the root, where both are exactly 0 by construction
        lines += ax.semilogy(chk.x[ok], chk.error[ok], label=labels.get(key, key))
    ax.set_xlabel(f"x ({length_unit})")
    ax.set_ylabel(f"|z₃ closed form − z₃ RK45| ({length_unit})")
    ax.set_title("Error of z₃ along the appendage")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig, axes, lines


def fundamental_plot(
    data: dict[str, np.ndarray], omega: float, length_unit: str = "ft", ax: Any = None
) -> tuple[Any, Any, list[Any]]:
    """The fundamental function f(x) on s = jω: expm, corrected form, printed form."""
    fig, axes = _figure(1, 1, ax, figsize=(6.4, 4.2))
    ax = axes[0, 0]
    x = data["x"]
    lines = ax.plot(x, data["expm"], "k-", lw=2.5, label="expm(Qx)[0,0] (reference)")
    lines += ax.plot(
        x, data["corrected"], "--", color="tab:green", label="(cos σx + cosh σx)/2 (corrected)"
    )
    lines += ax.plot(x, data["seed"], ":", color="tab:red", lw=2, label="Re{cos σx} (as printed)")
    ax.set_xlabel(f"x ({length_unit})")
    ax.set_ylabel("f(x) (dimensionless)")
    ax.set_title(f"Fundamental function on s = jω, ω = {omega:.3g} rad/s")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig, axes, lines


def convergence_plot(
    results: Sequence[ConvergenceResult], size_labels: Sequence[str] = (), axes: Any = None
) -> tuple[Any, Any, list[Any]]:
    """Relative frequency error of each mode against model size, log–log, one panel a method."""
    fig, axes = _figure(1, len(results), axes, figsize=(6.0 * len(results), 4.4))
    lines = []
    for j, res in enumerate(results):
        ax = axes[0, j]
        for k in range(res.exact.size):
            e = res.errors[:, k]
            ok = np.isfinite(e) & (e > 0)
            lines += ax.loglog(res.sizes[ok], e[ok], "o-", ms=3, label=f"mode {k + 1}")
        ax.set_xticks(res.sizes, [str(n) for n in res.sizes])
        ax.minorticks_off()
        ax.set_xlabel(size_labels[j] if j < len(size_labels) else "model size")
        ax.set_ylabel("relative error of ω (dimensionless)")
        ax.set_title(f"{METHODS.get(res.method, res.method)} vs exact")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    return fig, axes, lines


def save(fig: Any, path: str) -> None:
    """Write a figure as PNG and close it."""
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=110)
    plt.close(fig)
