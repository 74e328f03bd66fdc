"""hydroknee: simulation and adaptive control of hydraulic knee exoskeletons.

The plant (asymmetric cylinder, servo valve with deadband and leakage, knee linkage),
the disturbance-observer based adaptive RBF-network backstepping controllers with a
barrier Lyapunov function of Yang et al. (2022), and the reproduction of their study.

>>> from hydroknee import simulate, presets
>>> result = simulate(presets.get("retuned"), "sf")  # doctest: +SKIP
"""

__version__ = "0.1.0"

from . import presets  # noqa: E402
from .params import CONTROLLERS, Config, with_controller  # noqa: E402
from .sim.batch import run_batch, simulate_many  # noqa: E402
from .api import simulate  # noqa: E402
from .user_law import Y_CHANNELS  # noqa: E402

__all__ = ["CONTROLLERS", "Config", "presets", "run_batch", "simulate", "simulate_many",
           "with_controller", "Y_CHANNELS", "__version__"]
