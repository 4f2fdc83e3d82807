"""The ``flexhub`` command line."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from . import ExactModel, HubBeam, __version__


def _demo(args: argparse.Namespace) -> int:
    model = ExactModel(HubBeam.paper())
    print("Exact θ/u of the seed's Table 1 system (slug-ft-s):")
    for w in (0.5, 5.0, 20.0, 100.0, 1000.0):
        print(f"  ω = {w:8.2f} rad/s   θ/u = {model.hub_angle(1j * w).real: .6e} rad/(lbf·ft)")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="flexhub", description=__doc__)
    parser.add_argument("--version", action="version", version=f"flexhub {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("demo", help="print the paper system's exact θ/u at a few frequencies")
    args = parser.parse_args(argv)
    np.set_printoptions(precision=6)
    return _demo(args)


if __name__ == "__main__":
    sys.exit(main())
