"""A simulated run recorded as a rig records it: the measured channels with sensor noise.

``hydroknee simulate`` writes the plant's true states. A rig's encoder quantises the rod
position and its pressure transducers are noisy; this script writes a run's CSV the way
such a rig would have recorded it (docs/identify.md):

    python examples/rig_record.py truth.csv rig.csv --seed 1

The record has the columns ``t``, ``u``, ``x1``, ``Pb`` and ``Ps`` (SI units), one row per
sample, which ``hydroknee identify`` reads without options
(:func:`hydroknee.experiments.identify_data.synthetic_record`).
"""

from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", help="a CSV written by hydroknee simulate (one row per sample)")
    ap.add_argument("record", help="the record to write")
    ap.add_argument("--position-resolution", type=float, default=1e-6,
                    help="the encoder's quantisation step [m] (the physical presets')")
    ap.add_argument("--position-noise", type=float, default=0.0,
                    help="Gaussian noise on the rod position before quantisation, RMS [m]")
    ap.add_argument("--pressure-noise", type=float, default=1e4,
                    help="Gaussian noise on each pressure, RMS [Pa] (the physical presets')")
    ap.add_argument("--seed", type=int, default=0, help="seed of the noise")
    args = ap.parse_args(argv)

    from hydroknee.experiments.identify_data import synthetic_record
    from hydroknee.sim.results import read_csv

    synthetic_record(read_csv(args.run), args.record,
                     position_resolution=args.position_resolution,
                     position_noise=args.position_noise,
                     pressure_noise=args.pressure_noise, seed=args.seed)
    print(f"wrote {args.record}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
