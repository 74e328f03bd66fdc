"""Train a linear policy on hydroknee/KneeExo-v0 by the cross-entropy method (numpy only).

The policy is ``a = clip(w . obs + b, -1, 1)`` on the environment's eight scaled
channels (docs/gym.md). Each iteration draws ``--population`` parameter vectors from a
Gaussian, runs one episode with each (the same episode seeds for all, so that they are
compared on the same noise), keeps the ``--elite`` best and refits the Gaussian to them.
It prints the population's mean return and the best return per iteration, and with
``--save`` writes the final mean parameters (``.npy``).

Run ``python examples/gym_cem.py`` (a few seconds at the defaults, on the environment's
default plant, ``physical``); the test suite runs it (tests/gym/test_gym_learning.py).
"""

from __future__ import annotations

import argparse

import numpy as np


def episode_return(env, theta: np.ndarray, seed: int) -> float:
    """The return of one episode of the linear policy ``theta = (w, b)``."""
    w, b = theta[:-1], theta[-1]
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        a = float(np.clip(w @ obs + b, -1.0, 1.0))
        obs, reward, terminated, truncated, _ = env.step(np.array([a]))
        total += reward
        if terminated or truncated:
            return total


def train(iterations: int = 8, population: int = 24, elite: int = 6, duration: float = 0.5,
          seed: int = 0, sigma: float = 2.0, preset: str = "physical", verbose: bool = True):
    """Cross-entropy method on the linear policy.

    Parameters
    ----------
    iterations, population, elite : int
        CEM iterations, parameter vectors per iteration, vectors kept.
    duration : float
        Episode length, ``simulation.duration`` [s].
    seed : int
        Seed of the parameter draws and of the episodes' seeds.
    sigma : float
        Initial standard deviation of every parameter [-].
    preset : str
        The environment's preset.
    verbose : bool
        Print one line per iteration.

    Returns
    -------
    (ndarray, list of float)
        The final mean parameters and the population's mean return per iteration.
    """
    import gymnasium

    import hydroknee.gym  # noqa: F401  (registers hydroknee/KneeExo-v0)

    env = gymnasium.make("hydroknee/KneeExo-v0", preset=preset,
                         overrides={"simulation.duration": duration})
    rng = np.random.default_rng(seed)
    n = env.observation_space.shape[0] + 1
    mean, std = np.zeros(n), np.full(n, sigma)
    history = []
    for it in range(iterations):
        episode_seed = int(rng.integers(2 ** 31))
        thetas = mean + std * rng.standard_normal((population, n))
        returns = np.array([episode_return(env, th, episode_seed) for th in thetas])
        best = thetas[np.argsort(returns)[-elite:]]
        mean, std = best.mean(axis=0), best.std(axis=0) + 0.05
        history.append(float(returns.mean()))
        if verbose:
            print(f"iteration {it + 1}: mean return {returns.mean():10.2f}, "
                  f"best {returns.max():10.2f}")
    env.close()
    return mean, history


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--iterations", type=int, default=8)
    parser.add_argument("--population", type=int, default=24)
    parser.add_argument("--elite", type=int, default=6)
    parser.add_argument("--duration", type=float, default=0.5, help="episode length [s]")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--preset", default="physical")
    parser.add_argument("--save", default=None, help="write the final parameters (.npy)")
    args = parser.parse_args(argv)
    theta, _ = train(args.iterations, args.population, args.elite, args.duration, args.seed,
                     preset=args.preset)
    if args.save:
        np.save(args.save, theta)
    print("policy w =", np.array2string(theta[:-1], precision=3), "b =", f"{theta[-1]:.3f}")


if __name__ == "__main__":
    main()
