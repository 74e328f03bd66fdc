"""Reusable analyses, for any scenario and any controller, a user's included: the fidelity
ladder, the comparison, the Bode and margin analyses, the identification and its
excitation, the reference check, the figures' styles, and the fair tuning
(:mod:`hydroknee.experiments.tuning`). The paper's own record is :mod:`hydroknee.paper`,
which imports these and is imported by none of them."""
