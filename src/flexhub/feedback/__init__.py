"""What acts on a model from outside: controllers and the closed loop.

:mod:`.controllers` holds the control laws (PD, PID, rational, python-control systems);
:mod:`.roots` the certified complex root finder (argument principle) that the exact model's
closed-loop poles need; :mod:`.closed_loop` the closed loop of any model; :mod:`.margins` the
stability margins on the exact loop gain; :mod:`.locus` the root locus.
"""
