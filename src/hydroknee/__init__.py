"""hydroknee: simulation and adaptive control of hydraulic knee exoskeletons.

The plant (asymmetric cylinder, servo valve with deadband and leakage, knee linkage),
the disturbance-observer based adaptive RBF-network backstepping controllers with a
barrier Lyapunov function of Yang et al. (2022), and the reproduction of their study.
"""

from .params import CONTROLLERS, Config, with_controller
from .sim.simulate import simulate

__version__ = "0.1.0"

__all__ = ["CONTROLLERS", "Config", "simulate", "with_controller", "__version__"]
