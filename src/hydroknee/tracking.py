"""What hydroknee calls tracking, stated once for every report.

A run *tracks* when it completes with ``max |z1| < kb`` and its settled RMS error is below
:data:`TRACKING_FRACTION` ``kb`` (the project's reading of the paper's "track ...
successfully", claim C1, :mod:`hydroknee.paper.claims`), and it is *in a limit cycle*
when the chatter of its rod velocity exceeds :data:`LIMIT_CYCLE_FRACTION` of the
reference's rod velocity RMS (the metric ``limit_cycle``,
:mod:`hydroknee.sim.review`). The reusable analyses (the ladder, the comparison) and the
paper's claims read these numbers from here.
"""

#: Tracking criterion: settled RMS error below this fraction of kb [-].
TRACKING_FRACTION = 0.2
#: A run is in a limit cycle when its chatter RMS exceeds this fraction of the RMS of
#: the reference's rod velocity over the same settled window [-].
LIMIT_CYCLE_FRACTION = 0.1
