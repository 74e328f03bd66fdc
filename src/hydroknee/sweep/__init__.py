"""Sweeps: Monte Carlo and parameter grids at scale, as labelled arrays in Zarr.

A sweep spec (TOML, :mod:`.spec`) names a base scenario, controllers, seeds, a grid of
keys and random keys with their distributions (:mod:`.distributions`). :mod:`.plan`
expands it to a labelled array of runs cut into chunks and checks every point;
:mod:`.execute` runs the chunks (in this process or on Dask) through the compiled batch
and writes each into its region of the store (:mod:`.store`), resumably;
:mod:`.export` writes NetCDF, Parquet and MATLAB files, and :mod:`.report` the
statistics (with :mod:`.review`, what a reviewer reads), figures and a markdown report
(:mod:`.report_markdown`). ``docs/sweeps.md`` documents all of it.

Examples
--------
>>> from hydroknee import sweep
>>> plan, warnings = sweep.load("study.toml")               # doctest: +SKIP
>>> sweep.run(plan, "study.zarr", scheduler="processes")    # doctest: +SKIP
>>> ds = sweep.open_dataset("study.zarr")                   # doctest: +SKIP
>>> ds.violated.mean(("sample", "seed"))                    # doctest: +SKIP
"""

from .execute import SCHEDULERS, ChunkResult, SweepRun, estimate, run, run_chunk
from .plan import SweepPlan, check_points, load
from .spec import SweepError, SweepSpec, parse, parse_seeds
from .store import IncompleteStoreError, open_dataset, progress_of

__all__ = ["load", "parse", "parse_seeds", "run", "run_chunk", "estimate", "open_dataset",
           "progress_of", "check_points", "SweepPlan", "SweepSpec", "SweepRun", "ChunkResult",
           "SweepError", "IncompleteStoreError", "SCHEDULERS"]
