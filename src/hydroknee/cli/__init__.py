"""The ``hydroknee`` command line.

Commands: ``simulate`` (one controller), ``reproduce`` (the study), ``batch`` (many runs
in parallel), ``ladder`` (the study's controllers on every rung of the fidelity ladder),
``compare`` (the paper's law against the baselines, each with its tuned gains),
``bode`` (the plant's frequency response from an open-loop chirp), ``margins`` (the
sampled loop's linear margins per controller), ``experiment`` (an identification
experiment: a rig's input file and its scenario), ``identify`` (fit the plant to a
record and validate it), ``scenario show``
(print a complete scenario as TOML), ``scenario check`` (validate a scenario file
without running it) and ``scenario upgrade`` (rewrite a file of an older layout), ``reference show`` (what a reference asks of the mechanism and the
valve), ``kinematics`` (the ``[kinematics]`` section of a mounting, and back), and
``sweep check``, ``sweep run``, ``sweep export``, ``sweep report`` (Monte Carlo and
parameter sweeps into a Zarr store, :mod:`hydroknee.sweep`), and ``report`` (the
interactive ``report.html`` of a result directory, :mod:`hydroknee.report_html`; the
commands that write a result directory take ``--html`` to write it with the results),
and ``tune`` (a controller's gains, a user's law's included, by the comparison's fair
search).
``simulate``, ``reproduce`` and ``batch`` take ``--scenario FILE.toml`` or ``--preset
NAME``, then ``--set KEY=VALUE`` overrides on top (format: ``docs/scenarios.md``).

One module per command group (:mod:`.run`, :mod:`.batch`, :mod:`.ladder`, :mod:`.compare`,
:mod:`.bode`, :mod:`.scenario`, :mod:`.sweep`, :mod:`.reference`, :mod:`.kinematics`,
:mod:`.report`), each
a thin layer over :mod:`hydroknee.runner`, :mod:`hydroknee.experiments` and
:mod:`hydroknee.sweep`; the options, messages and
signal handling they share are in :mod:`.common`. No module of the library imports from
here.

Exit codes:

- 0: success (``reproduce`` also when a controller stopped early: the event is part of
  the study's result and recorded in ``metrics.json``);
- 1: an unexpected internal error;
- 2: bad input: a message names each wrong key (or option), its value, the allowed
  range and the reason (all problems at once; a refused option is reported as
  ``error: invalid command line:`` in the form of ``error: invalid scenario:``); nothing is simulated or written; also an existing
  output (directory or file) without ``--force``, or an output whose directory does
  not exist (only the output itself is created);
- 3-8: ``simulate`` stopped early at an event; its outputs up to the event are written:
  3 ``end_stop_b`` (chamber b volume reached zero), 4 ``end_stop_s`` (chamber s volume
  reached zero), 5 ``out_of_reach`` (actuator length outside the linkage's triangle),
  6 ``barrier_violation`` (``|z1| >= kb`` under a barrier law), 7 ``non_finite``
  (non-finite state or control), 8 ``integration_unstable`` (a step diverged); in
  general ``2 + `` the event's status code in :mod:`hydroknee.layout`; ``batch``
  exits 0 when at least one run completed (stderr says how many stopped) and, when
  every run stopped, with the code of the event that stopped most of them (9:
  ``no_plant_step``);
- ``identify`` exits 3 when a fitted parameter does not move the output of the record
  (a zero Jacobian column: named, with an excitation that would move it);
- 130 / 143: interrupted by SIGINT (Ctrl-C) / SIGTERM; no result directory is left
  under its final name.
"""

from __future__ import annotations

from .batch import batch
from .compare import compare
from .bode import bode
from .experiment import experiment
from .identify import identify
from .common import EVENT_EXIT_CODES, EXIT_EVENT, EXIT_USAGE, InputError, main
from .kinematics import kinematics
from .ladder import ladder
from .leg import leg
from .margins import margins
from .reference import reference
from .report import report
from .run import reproduce, simulate
from .scenario import scenario
from .sweep import sweep
from .tune import tune

main.add_command(reproduce)
main.add_command(simulate)
main.add_command(batch)
main.add_command(ladder)
main.add_command(compare)
main.add_command(bode)
main.add_command(experiment)
main.add_command(identify)
main.add_command(scenario)
main.add_command(sweep)
main.add_command(reference)
main.add_command(kinematics)
main.add_command(report)
main.add_command(leg)
main.add_command(tune)
main.add_command(margins)

__all__ = ["main", "InputError", "EVENT_EXIT_CODES", "EXIT_EVENT", "EXIT_USAGE"]
