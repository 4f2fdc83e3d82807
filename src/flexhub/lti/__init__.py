"""Linear-system building blocks the models are made of: modal models, state space, responses.

:mod:`.roots` holds the certified complex root finder (argument-principle counts, secant
polishing) that both the damped exact model's poles and the exact closed loop's poles use.

Nothing here knows the exact solution or the discretisations; :mod:`flexhub.exact` and
:mod:`flexhub.approx` build on these.
"""
