"""The search boxes of the backstepping law (its presets' own, log10 of each key) and
the command constraint on each plant: the ``retuned`` preset's rated-flow limit and the
``physical-2026a`` preset's rated input. The presets' own retune
(:mod:`hydroknee.paper.search.retune`) searched them first; the fair tuning
(:mod:`hydroknee.experiments.tuning.fair`) searches the backstepping law in the same box
under the same constraints, beside the baselines' boxes from their declarations.
"""

from __future__ import annotations

#: Search box of :func:`~hydroknee.paper.search.retune.retune`: dotted key to ``(log10 lower, log10 upper)``.
RETUNE_BOUNDS: dict[str, tuple[float, float]] = {
    "controller.backstepping.k1": (0.5, 2.5),                 # 3.2 ... 316 1/s   (paper 20)
    "controller.backstepping.k2": (1.0, 4.0),                 # 10 ... 1e4 1/s    (paper 60)
    "controller.backstepping.k3": (2.0, 4.0),                 # 100 ... 1e4 1/s   (paper 100)
    "controller.backstepping.kd": (0.0, 2.7),                 # 1 ... 500 1/s     (paper 5)
    "controller.backstepping.adaptation_gain": (0.0, 4.0),    # 1 ... 1e4         (paper 120)
    "controller.backstepping.sigma": (-4.0, 0.0),             # 1e-4 ... 1        (paper 0.01)
    "controller.backstepping.observer_epsilon": (-3.7, -2.0),  # 0.2 ... 10 ms    (paper 2 ms)
}

#: Starting point of :func:`~hydroknee.paper.search.retune.retune` (docs/search.md), seeded
#: into the initial population.
RETUNE_START: dict[str, float] = {
    "controller.backstepping.k1": 20.0, "controller.backstepping.k2": 60.0, "controller.backstepping.k3": 3000.0,
    "controller.backstepping.kd": 50.0, "controller.backstepping.adaptation_gain": 120.0,
    "controller.backstepping.sigma": 0.01, "controller.backstepping.observer_epsilon": 0.002,
}

#: Largest valve flow command ``kv max|u|`` :func:`~hydroknee.paper.search.retune.retune` allows [m^3/s]: the
#: rated flow of the +-10 V, ``kv = 3e-5`` servo valve sized (docs/reconstruction.md) for the
#: study's peak flow of about 1.8e-4 m^3/s (with ``kv = 3e-6``: ``max|u| <= 100 V``).
RETUNE_MAX_FLOW = 3e-4

#: Search box of :func:`~hydroknee.paper.search.retune.retune_physical` (log10): the loops ``k1``, ``k2 + kd`` and ``k3``
#: stay below 1200 1/s, from where validation refuses the 1 kHz sampled law (kT >= 1.2),
#: and the observer's epsilon above 3.4 ms, from where it refuses the sampled high-gain
#: observer (T / epsilon >= 0.3). (A pilot with ``k1 <= 316`` found its best on that
#: bound: docs/search.md.)
PHYSICAL_BOUNDS: dict[str, tuple[float, float]] = {
    "controller.backstepping.k1": (0.5, 3.08),                 # 3.2 ... 1200 1/s
    "controller.backstepping.k2": (1.0, 3.08),                 # 10 ... 1200 1/s
    "controller.backstepping.k3": (1.0, 3.08),                 # 10 ... 1200 1/s
    "controller.backstepping.kd": (0.0, 3.08),                 # 1 ... 1200 1/s
    "controller.backstepping.adaptation_gain": (0.0, 4.0),     # 1 ... 1e4
    "controller.backstepping.sigma": (-4.0, 0.0),              # 1e-4 ... 1
    "controller.backstepping.observer_epsilon": (-2.47, -1.3),  # 3.4 ... 50 ms
}

#: The box of the warning-free variant (``retune_physical(warning_free=True)``): below
#: the sampled law's warning thresholds, loops under 600 1/s (kT < 0.6) and epsilon above
#: 6.7 ms (T / epsilon < 0.15). Recorded as a pilot in docs/search.md: no gains there keep
#: the rod tracking within 10 V.
PHYSICAL_BOUNDS_WARNING_FREE: dict[str, tuple[float, float]] = {
    **PHYSICAL_BOUNDS,
    "controller.backstepping.k1": (0.5, 2.77), "controller.backstepping.k2": (1.0, 2.77),
    "controller.backstepping.k3": (1.0, 2.77), "controller.backstepping.kd": (0.0, 2.77),
    "controller.backstepping.observer_epsilon": (-2.17, -1.3),
}

#: Starting point of :func:`~hydroknee.paper.search.retune.retune_physical`, placed in the initial population: the best
#: gains of the same search under the weaker bound (``command_window = "settled"``, from
#: ``x1(0) = 0``; docs/search.md), which also meet the whole-run bound from the
#: reference's start. A start from generic gains (``k1 = 20, k2 = 300, k3 = 500, kd =
#: 100, Phi_h = 120, sigma_h = 0.01, epsilon = 10 ms``) found 3.97 mm in the same budget.
PHYSICAL_START: dict[str, float] = {
    "controller.backstepping.k1": 340.6, "controller.backstepping.k2": 1161.0, "controller.backstepping.k3": 1180.0,
    "controller.backstepping.kd": 1.945, "controller.backstepping.adaptation_gain": 7796.0,
    "controller.backstepping.sigma": 0.1977, "controller.backstepping.observer_epsilon": 0.03865,
}


#: The command limit of :func:`~hydroknee.paper.search.retune.retune_physical`: the valve's rated input [V].
PHYSICAL_MAX_COMMAND = 10.0
