"""Upper bounds of the physical quantities a scenario's fields take
(:mod:`hydroknee.params`): each lies orders of magnitude beyond any hydraulic servo
drive, let alone a knee exoskeleton's, and keeps every product validation forms from
them (forces, stiffnesses, rates, flows) far from the largest float, so that an absurd
value is refused with its range instead of overflowing somewhere downstream."""

from __future__ import annotations

#: Piston area [m^2]: a bore of 1.13 m, the size of the largest press cylinders built; a
#: knee actuator's is 7 cm^2 (Table 1).
MAX_AREA = 1.0
#: Chamber volume [m^3]: a thousand litres of oil in one chamber (Table 1: 92 and 7 cm^3).
MAX_VOLUME = 1.0
#: Absolute pressure [Pa]: 1 GPa (10 kbar); industrial hydraulics run to 70 MPa,
#: ultra-high-pressure pumps to about 600 MPa.
MAX_PRESSURE = 1e9
#: Force [N]: what the largest cylinder makes at the largest pressure.
MAX_FORCE = MAX_AREA * MAX_PRESSURE
#: Effective bulk modulus [Pa]: above every hydraulic liquid (mineral oil 1.4-1.8 GPa,
#: water 2.2 GPa); the effective value of oil, hoses and air lies below the liquid's.
MAX_BULK_MODULUS = 1e10
#: Mass on the rod [kg]: ten tonnes; a leg through the knee linkage appears at the rod as
#: 20-240 kg, the paper's is 10 kg.
MAX_MASS = 1e4
#: Viscous damping [N s/m]: the largest force at 1 m/s.
MAX_DAMPING = MAX_FORCE / 1.0
#: Flow [m^3/s]: 60 000 L/min; servo valves are rated up to a few thousand L/min.
MAX_FLOW = 1.0
#: Valve flow gain [m^3/(s V)]: that flow for one volt of command.
MAX_VALVE_GAIN = MAX_FLOW
#: Leakage coefficient [m^3/(s Pa)]: the largest flow through the seals at 1 MPa (the
#: reconstruction's: 1e-13 and 1e-14).
MAX_LEAKAGE = MAX_FLOW / 1e6
#: Spool bandwidth [Hz]: servo valves reach a few hundred Hz, piezo-driven ones 1-2 kHz.
MAX_SPOOL_BANDWIDTH = 1e4
#: Spool slew rate [V/s]: a full 10 V stroke in 1 us; servo valves' pilot stages limit
#: the spool to a full stroke in a few milliseconds (a few kV/s).
MAX_SLEW_RATE = 1e7
#: Entrained air's volume fraction at the atmosphere [-]: beyond it oil is a foam, not the
#: dispersed bubbles plant.fluid's mixture assumes (docs/fluid.md).
MAX_AIR_FRACTION = 0.2
#: Linkage length [m]: ten metres, twenty times a human thigh (about 0.25 x height).
MAX_LENGTH = 10.0
#: Inertia about the knee [kg m^2]: the largest mass at the largest length; a shank and
#: foot is about 0.4 kg m^2 (Winter's anthropometric fractions, docs/exoskeleton.md).
MAX_INERTIA = MAX_MASS * MAX_LENGTH ** 2
#: Joint torque [N m]: the largest force at the largest arm; a knee's is 100 N m or less.
MAX_TORQUE = MAX_FORCE * MAX_LENGTH
#: Rotational damping [N m s/rad]: the largest torque at 1 rad/s.
MAX_ROTARY_DAMPING = MAX_TORQUE / 1.0
#: Rate of a passive elastic moment's exponential [1/rad]: the fits of the knee's passive
#: moment have 5-30 /rad; at 50 /rad the exponential stays finite over a whole turn.
MAX_ELASTIC_RATE = 50.0
#: Gravity [m/s^2]: ten times the Earth's.
MAX_GRAVITY = 100.0
