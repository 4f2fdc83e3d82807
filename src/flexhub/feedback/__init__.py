"""What acts on a model from outside: controllers and the closed loop.

:mod:`.controllers` holds the control laws (PD, PID, rational, python-control systems);
:mod:`.closed_loop` the closed loop of any model; :mod:`.margins` the stability margins on the
exact loop gain; :mod:`.locus` the root locus. The certified complex root finder they use is
:mod:`flexhub.lti.roots`.
"""
