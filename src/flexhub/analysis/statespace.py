"""A plain-array state-space model with python-control interop."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class StateSpaceModel:
    """``ẋ = A x + B u``, ``y = C x + D u`` with named inputs, outputs and states."""

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    states: tuple[str, ...]

    def __call__(self, s: ArrayLike) -> NDArray[np.complex128]:
        """Transfer matrix at complex ``s``: shape ``s.shape + (n_outputs, n_inputs)``."""
        sa = np.asarray(s, dtype=complex)
        flat = sa.reshape(-1)
        n = self.A.shape[0]
        # Diagonalise once; fall back to a solve per point for defective A (rigid-body block).
        out = np.empty((flat.size, self.C.shape[0], self.B.shape[1]), dtype=complex)
        eye = np.eye(n)
        for i, si in enumerate(flat):
            out[i] = self.C @ np.linalg.solve(si * eye - self.A, self.B) + self.D
        return out.reshape(sa.shape + out.shape[1:])

    def to_control(self):
        """``control.StateSpace`` with the same names (needs ``flexhub[control]``)."""
        import control

        return control.ss(
            self.A,
            self.B,
            self.C,
            self.D,
            inputs=list(self.inputs),
            outputs=list(self.outputs),
            states=list(self.states),
        )
