"""Linear-system building blocks the models are made of: modal models, state space, responses.

Nothing here knows the exact solution or the discretisations; :mod:`flexhub.exact` and
:mod:`flexhub.approx` build on these.
"""
