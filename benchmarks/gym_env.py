"""Speed of the Gymnasium environment ``hydroknee/KneeExo-v0`` (target >= 20 000 steps/s).

One environment on its default preset, ``physical`` (the sized leg plant with 1 % air and
one sample of delay, 1 kHz control, the automatic plant step: 32 RK4 steps per sample),
stepped by a fixed sequence of actions: the commands of the paper's ``sf`` law recorded in
one episode (:mod:`hydroknee.gym.policies`), replayed, so that the valve moves as under
control and the law's own cost is not timed. Measured:

1. environment steps per second through ``gymnasium.make`` (its wrappers included) and
   on the unwrapped environment;
2. the compiled plant alone over the same samples (``plant_steps``, what one step
   cannot avoid), and so the environment's own cost per step (Python, the observation,
   the info).

Each figure is the median of ``--repeats`` episodes of ``--duration`` seconds.

    python benchmarks/gym_env.py [--write] [--smoke]

``--write`` replaces the "Gymnasium environment" section of benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _results import write_section  # noqa: E402  (the one writer of RESULTS.md)
SECTION = "## Gymnasium environment"
TARGET = 20_000


def _sf_actions(env):
    """The actions of the sf law over one episode of ``env`` (seed 0)."""
    from hydroknee.gym import policies

    obs, _ = env.reset(seed=0)
    policy = policies.sf(env.unwrapped.config)
    actions = []
    while True:
        a = policy(obs)
        actions.append(a)
        obs, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            return actions


def _episode_rate(env, actions) -> float:
    env.reset(seed=0)
    t0 = time.perf_counter()
    for a in actions:
        env.step(a)
    return len(actions) / (time.perf_counter() - t0)


def _plant_rate(env, actions) -> float:
    """Samples per second of the compiled plant alone under the same valve commands."""
    from hydroknee.gym.episode import Episode
    from hydroknee.sim.closed_loop import plant_steps

    ep = Episode.of(env.unwrapped.config)
    lim = env.unwrapped.config.plant.command_limit
    N = ep.samples_per_step
    us = [float(a[0]) * lim for a in actions]
    t0 = time.perf_counter()
    for k, u in enumerate(us):
        plant_steps(ep.X, u, ep.p, ep.rand, k * N, N, ep.n_steps, ep.per_draw)
    return len(us) / (time.perf_counter() - t0)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=2.0, help="episode length [s]")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--smoke", action="store_true", help="a tiny run that checks the paths")
    args = ap.parse_args(argv)
    duration, repeats = (0.05, 2) if args.smoke else (args.duration, args.repeats)

    import gymnasium

    import hydroknee.gym  # noqa: F401
    from hydroknee.gym.episode import DEFAULT_PRESET

    env = gymnasium.make("hydroknee/KneeExo-v0", preset=DEFAULT_PRESET,
                         overrides={"simulation.duration": duration})
    actions = _sf_actions(env)
    _episode_rate(env, actions)  # loads the compiled code
    _plant_rate(env, actions)
    load = os.getloadavg()[0]
    wrapped = statistics.median(_episode_rate(env, actions) for _ in range(repeats))
    bare = statistics.median(_episode_rate(env.unwrapped, actions) for _ in range(repeats))
    plant = statistics.median(_plant_rate(env, actions) for _ in range(repeats))
    N = env.unwrapped._ep.samples_per_step
    cfg = env.unwrapped.config
    delay = cfg.controller.delay_samples
    per_step = 1e6 / wrapped
    plant_us = 1e6 / plant
    lines = [
        SECTION,
        "",
        f"Written by `python benchmarks/gym_env.py --write`: one `hydroknee/KneeExo-v0` on "
        f"the `{DEFAULT_PRESET}` preset (load `{cfg.plant.load}`, "
        f"{cfg.plant.air_fraction * 100:g} % air, {delay} sample{'' if delay == 1 else 's'} of "
        f"delay; 1 kHz control, plant step {cfg.simulation.dt:g} s, {N} RK4 steps per "
        f"sample), the `sf` law's actions of one {duration:g} s episode "
        f"replayed ({len(actions)} steps), median of {repeats} episodes; "
        f"{platform.machine()}, Python {platform.python_version()}, 2 cores shared with "
        f"other jobs (load average {load:.1f} at the start), so the figures are those of a "
        "loaded machine.",
        "",
        "| path | steps/s | us/step |",
        "|---|---|---|",
        f"| `gymnasium.make(...)` (with its wrappers) | {wrapped:,.0f} | {1e6 / wrapped:.1f} |",
        f"| the unwrapped environment | {bare:,.0f} | {1e6 / bare:.1f} |",
        f"| the compiled plant alone (`plant_steps`, {N} steps) | {plant:,.0f} | {plant_us:.1f} |",
        "",
        f"Target >= {TARGET:,} environment steps/s: {wrapped:,.0f} "
        f"({'met' if wrapped >= TARGET else 'not met'}). The environment's own work per "
        f"step (the action, the delay line, the observation, the reward and the info, and "
        f"gymnasium's wrappers) is {per_step - plant_us:.1f} us of the {per_step:.1f} us.",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write and not args.smoke:
        write_section(SECTION, text)


if __name__ == "__main__":
    sys.exit(main())
