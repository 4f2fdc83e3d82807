"""Derive the characteristic functions Δ_c, Δ_f and write their coefficients (needs sympy).

    python tools/characteristic_coefficients.py            # print the generated module
    python tools/characteristic_coefficients.py --write    # (re)write it in the package

Derivation (as in :func:`flexhub.exact.functions.small_tip`): with x̂ = x/L and the Krylov
functions f₀ = (ch + c)/2, f₁ = (sh + s)/(2λ), f₂ = (ch − c)/(2λ²), f₃ = (sh − s)/(2λ³) of λ
(ch = cosh λ, sh = sinh λ, c = cos λ, s = sin λ, μ = λ⁴), the tip conditions with θ = 1 are a
2×2 system in C = L w''(0), D = L² w'''(0); its determinant gives the clamped-hub function
``Δ_c = −2 det`` and the hub torque gives the free-hub one ``Δ_f = −2 μ Den``. Each is
expanded, reduced with ch² = 1 + sh² and c² = 1 − s², and collected on the five products
1, sh·c, ch·s, ch·c, sh·s — every term of degree ≤ 1 in the hyperbolic and in the
trigonometric functions, which is what lets the package scale them by e^{−λ} without overflow.
The coefficients are polynomials in λ and the four ratios r̂, m̂, ĵ, ĥ (``HubBeam.dimensionless``).

The output is ``src/flexhub/exact/_coefficients.py``, with a "generated, do not edit" header;
``tests/test_coefficients.py`` checks it against the hand-factored copies in
``functions.py`` (``_coefficients`` and ``hub_ratio_real``), and, where sympy is installed,
that this script still produces it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import sympy as sp

OUT = Path(__file__).resolve().parents[1] / "src" / "flexhub" / "exact" / "_coefficients.py"
BASIS = ("1", "sh*c", "ch*s", "ch*c", "sh*s")


def derive() -> tuple[list[sp.Expr], list[sp.Expr]]:
    lam, r, m, j, h = sp.symbols("lam r m j h", positive=True)
    ch, sh, c, s = sp.symbols("ch sh c s")
    mu = lam**4
    f0 = (ch + c) / 2
    f1 = (sh + s) / (2 * lam)
    f2 = (ch - c) / (2 * lam**2)
    f3 = (sh - s) / (2 * lam**3)
    m11 = mu * (f3 + m * f2)
    m12 = f0 + m * mu * f3
    m21 = f0 - j * mu * f1
    m22 = f1 - j * mu * f2
    rhs1 = -((r * f1 + f2) + m * (r * f0 + f1))
    rhs2 = -((r * f2 + f3) - j * (r * mu * f3 + f0))
    det = m11 * m22 - m12 * m21
    nc = rhs1 * m22 - m12 * rhs2
    nd = m11 * rhs2 - rhs1 * m21
    den = -h * det + r * nd - nc
    out = []
    for expr in (-2 * det, -2 * mu * den):
        e = sp.expand(expr)
        e = sp.expand(e.subs({ch**2: 1 + sh**2, c**2: 1 - s**2}))
        poly = sp.Poly(e, ch, sh, c, s)
        coef = dict.fromkeys(BASIS, sp.Integer(0))
        for (a, b, cc, d), k in poly.terms():
            key = {
                (0, 0, 0, 0): "1",
                (0, 1, 1, 0): "sh*c",
                (1, 0, 0, 1): "ch*s",
                (1, 0, 1, 0): "ch*c",
                (0, 1, 0, 1): "sh*s",
            }.get((a, b, cc, d))
            if key is None:
                # sh²·s² and similar must cancel after the reduction; anything else is a bug
                raise AssertionError(f"term ch^{a} sh^{b} c^{cc} s^{d} survives: {k}")
            coef[key] += k
        out.append([sp.factor(sp.simplify(coef[k])) for k in BASIS])
    return out[0], out[1]


def render() -> str:
    dc, df = derive()
    lines = [
        '"""Coefficients of Δ_c and Δ_f on (1, sh·c, ch·s, ch·c, sh·s): GENERATED, DO NOT EDIT.',
        "",
        "Written by tools/characteristic_coefficients.py (sympy); see its docstring for the",
        "derivation. tests/test_coefficients.py checks these against the hand-factored copies in",
        "flexhub/exact/functions.py.",
        '"""',
        "",
        "from typing import Any",
        "",
        "",
        "def coefficients(",
        "    lam: Any, r: float, m: float, j: float, h: float",
        ") -> tuple[tuple[Any, ...], tuple[Any, ...]]:",
        '    """(Δ_c, Δ_f) coefficients, ordered (1, sh·c, ch·s, ch·c, sh·s)."""',
    ]
    lam = sp.Symbol("lam", positive=True)
    for name, coefs in (("dc", dc), ("df", df)):
        lines.append(f"    {name} = (")
        for k in coefs:
            lines.append(f"        {sp.pycode(sp.horner(sp.expand(k), wrt=lam))},")
        lines.append("    )")
    lines.append("    return dc, df")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help=f"write {OUT.name} in the package")
    args = ap.parse_args(argv)
    text = render()
    if args.write:
        OUT.write_text(text, encoding="utf-8")
        print(f"wrote {OUT}", file=sys.stderr)
    else:
        print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
