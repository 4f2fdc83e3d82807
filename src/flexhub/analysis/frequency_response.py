"""Frequency-response data: ω in rad/s and the complex response, with display views."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class FrequencyResponse:
    """A sampled frequency response ``H(jω)``.

    ``omega`` is always in rad/s. dB, degrees and Hz are views for display.
    """

    omega: NDArray[np.float64]
    response: NDArray[np.complex128]
    output: str = "hub angle θ/u"
    model: str = ""

    @property
    def magnitude(self) -> NDArray[np.float64]:
        return np.abs(self.response)

    @property
    def magnitude_db(self) -> NDArray[np.float64]:
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(self.magnitude)

    @property
    def phase(self) -> NDArray[np.float64]:
        """Unwrapped phase in rad."""
        return np.unwrap(np.angle(self.response))

    @property
    def phase_deg(self) -> NDArray[np.float64]:
        return np.degrees(self.phase)

    @property
    def frequency(self) -> NDArray[np.float64]:
        """Frequency in Hz."""
        return self.omega / (2.0 * np.pi)

    def to_control(self):
        """``control.FrequencyResponseData`` (needs ``flexhub[control]``)."""
        import control

        return control.frd(self.response, self.omega)

    def rows(self) -> list[dict[str, float]]:
        """One dict per frequency: ω, magnitude, phase (deg), real and imaginary parts."""
        return [
            {
                "omega_rad_s": float(w),
                "magnitude": float(m),
                "phase_deg": float(p),
                "real": float(h.real),
                "imag": float(h.imag),
            }
            for w, m, p, h in zip(
                self.omega, self.magnitude, self.phase_deg, self.response, strict=True
            )
        ]
