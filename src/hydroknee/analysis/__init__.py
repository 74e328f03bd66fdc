"""Analyses of a configuration that need no simulation: the closed loop's rates and time
scales and the sampled loop's bound (:mod:`~hydroknee.analysis.rates`).

Below :mod:`hydroknee.sim` and :mod:`hydroknee.validation`, which both import it; it
imports neither of them (tests/test_layering.py).
"""
