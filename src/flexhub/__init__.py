"""flexhub: exact frequency-domain models of a flexible rotating spacecraft.

A rigid hub turning about one axis, a flexible Euler–Bernoulli appendage and a tip mass with
rotary inertia (Elgohary & Turner). Every model answers the same questions under the same names:
``hub_angle(s)``, ``deflection(s, x)``, ``natural_frequencies(n, hub)``, ``state_space(...)``.
"""

from .analysis.convergence import ConvergenceResult, convergence
from .analysis.frequency_response import FrequencyResponse
from .analysis.modal import ModalModel
from .analysis.statespace import StateSpaceModel
from .approx.assumed_modes import AssumedModesModel
from .approx.finite_elements import FiniteElementModel
from .exact.gss import GSS
from .exact.transfer import ExactModel
from .model import Model, ModeShapes, Output
from .system import HubBeam

__version__ = "0.1.0"

__all__ = [
    "GSS",
    "AssumedModesModel",
    "ConvergenceResult",
    "ExactModel",
    "FiniteElementModel",
    "FrequencyResponse",
    "HubBeam",
    "ModalModel",
    "ModeShapes",
    "Model",
    "Output",
    "StateSpaceModel",
    "__version__",
    "convergence",
]
