"""Distributions of the uncertain parameters of a Monte Carlo sweep.

A ``[random]`` entry of a sweep spec names one distribution per key::

    "plant.bulk_modulus"   = { dist = "uniform", low = 7e8, high = 1.1e9 }
    "plant.mass"           = { dist = "uniform", relative = 0.2 }     # base * (1 +- 0.2)
    "plant.valve_gain"     = { dist = "normal", mean = 3e-6, std = 3e-7, low = 1e-6 }
    "plant.deadband_upper" = { dist = "lognormal", median = 1.5, sigma = 0.2 }
    "sensor.velocity"      = { dist = "choice", values = ["exact", "difference"] }

Every distribution draws by inversion of its cumulative distribution function from one
stream of uniform numbers, ``numpy.random.Generator(PCG64)`` seeded with
``SeedSequence([seed, crc32(key)])``: the draws of a key depend only on the sweep's
``random.seed``, the key and the number of samples, not on the other keys of the spec
or their order.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..scenario import Problem

#: Names of the distributions a ``[random]`` entry may ask for.
DISTRIBUTIONS = ("uniform", "normal", "lognormal", "choice")


def key_stream(seed: int, key: str) -> np.random.Generator:
    """The generator of the draws of ``key``: PCG64 seeded with
    ``SeedSequence([seed, crc32(key)])``."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(
        [int(seed), zlib.crc32(key.encode("utf-8"))])))


@dataclass(frozen=True)
class Uniform:
    """Uniform on ``[low, high)``.

    Attributes
    ----------
    low, high : float
        Bounds, in the unit of the key.
    """

    low: float
    high: float
    name = "uniform"

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Quantile function: ``low + (high - low) u``."""
        return self.low + (self.high - self.low) * u

    def to_dict(self) -> dict:
        return {"dist": self.name, "low": self.low, "high": self.high}


@dataclass(frozen=True)
class Normal:
    """Normal with mean ``mean`` and standard deviation ``std``, truncated to
    ``[low, high]`` (either bound may be infinite: no truncation on that side).

    Drawn as ``mean + std * Phi^-1(Phi(a) + u (Phi(b) - Phi(a)))`` with
    ``a = (low - mean)/std``, ``b = (high - mean)/std`` (:func:`scipy.stats.truncnorm`,
    which keeps its precision in the tails).
    """

    mean: float
    std: float
    low: float = -math.inf
    high: float = math.inf
    name = "normal"

    def ppf(self, u: np.ndarray) -> np.ndarray:
        from scipy.stats import truncnorm

        a, b = (self.low - self.mean) / self.std, (self.high - self.mean) / self.std
        return truncnorm.ppf(u, a, b, loc=self.mean, scale=self.std)

    def to_dict(self) -> dict:
        out = {"dist": self.name, "mean": self.mean, "std": self.std}
        if math.isfinite(self.low):
            out["low"] = self.low
        if math.isfinite(self.high):
            out["high"] = self.high
        return out


@dataclass(frozen=True)
class LogNormal:
    """Log-normal: ``log x ~ N(log median, sigma^2)``; ``sigma`` is the standard
    deviation of ``log x`` [-]."""

    median: float
    sigma: float
    name = "lognormal"

    def ppf(self, u: np.ndarray) -> np.ndarray:
        from scipy.special import ndtri

        return self.median * np.exp(self.sigma * ndtri(u))

    def to_dict(self) -> dict:
        return {"dist": self.name, "median": self.median, "sigma": self.sigma}


@dataclass(frozen=True)
class Choice:
    """One of ``values``, with probabilities proportional to ``weights`` (default:
    equal)."""

    values: tuple
    weights: tuple[float, ...] | None = None
    name = "choice"

    def probabilities(self) -> np.ndarray:
        w = np.ones(len(self.values)) if self.weights is None else np.asarray(self.weights, float)
        return w / w.sum()

    def ppf(self, u: np.ndarray) -> np.ndarray:
        edges = np.cumsum(self.probabilities())
        idx = np.minimum(np.searchsorted(edges, u, side="right"), len(self.values) - 1)
        return np.asarray(self.values, dtype=object)[idx]

    def to_dict(self) -> dict:
        out = {"dist": self.name, "values": list(self.values)}
        if self.weights is not None:
            out["weights"] = list(self.weights)
        return out


Distribution = Uniform | Normal | LogNormal | Choice


def draw(dist: Distribution, n: int, seed: int, key: str) -> np.ndarray:
    """``n`` draws of ``dist`` for ``key`` (see :func:`key_stream`)."""
    u = key_stream(seed, key).random(int(n))
    return dist.ppf(u)


# ---- parsing ----------------------------------------------------------------------------

_PARAMS = {
    "uniform": ({"low", "high", "relative"}, set()),
    "normal": ({"mean", "std", "low", "high"}, {"mean", "std"}),
    "lognormal": ({"median", "sigma"}, {"median", "sigma"}),
    "choice": ({"values", "weights"}, {"values"}),
}


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) \
        and math.isfinite(value)


def parse(key: str, table: Any, base_value: Any, annotation) -> tuple[Distribution | None,
                                                                      list[Problem]]:
    """A distribution from its spec table, or the problems with it.

    Parameters
    ----------
    key : str
        The canonical dotted key the distribution is for (``plant.mass``).
    table : object
        The spec's value for it (a table with ``dist`` and its parameters).
    base_value : object
        The key's value in the base scenario (``relative`` bounds are around it).
    annotation : type
        The key's type: ``uniform``, ``normal`` and ``lognormal`` need a ``float`` key;
        ``choice`` takes values of any type.

    Returns
    -------
    (Distribution or None, list of Problem)
    """
    where = f"random.{key}"
    if not isinstance(table, dict):
        return None, [Problem(where, table, "a table such as { dist = \"uniform\", low = 1.0, "
                              "high = 2.0 }", "a [random] entry must be a table naming a "
                              "distribution")]
    name = table.get("dist")
    if name not in DISTRIBUTIONS:
        return None, [Problem(f"{where}.dist", name if name is not None else "(missing)",
                              "one of " + ", ".join(DISTRIBUTIONS), "unknown distribution"
                              if name is not None else "no distribution named")]
    allowed, required = _PARAMS[name]
    problems = [Problem(f"{where}.{p}", table[p], f"parameters of {name}: "
                        + ", ".join(sorted(allowed)), f"not a parameter of the {name} "
                        "distribution") for p in table if p != "dist" and p not in allowed]
    problems += [Problem(f"{where}.{p}", "(missing)", "a number", f"the {name} distribution "
                         f"needs {p}") for p in sorted(required) if p not in table]
    if name != "choice" and annotation is not float:
        problems.append(Problem(where, table, "dist = \"choice\" for a key that is not a "
                                "number", f"{key} takes {getattr(annotation, '__name__', 'a choice')}"
                                f" values; {name} draws real numbers"))
    numeric = [p for p in table if p in allowed and p not in ("dist", "values", "weights")]
    for p in numeric:
        if not _number(table[p]):
            problems.append(Problem(f"{where}.{p}", table[p], "a finite number",
                                    "must be a number"))
    if problems:
        return None, problems
    t = {p: float(table[p]) for p in numeric}
    if name == "uniform":
        return _uniform(where, t, base_value)
    if name == "normal":
        return _normal(where, t)
    if name == "lognormal":
        out = []
        if not t["median"] > 0:
            out.append(Problem(f"{where}.median", t["median"], "> 0", "the median of a "
                               "log-normal distribution must be positive"))
        if not t["sigma"] > 0:
            out.append(Problem(f"{where}.sigma", t["sigma"], "> 0", "the standard deviation "
                               "of log x must be positive"))
        return (None, out) if out else (LogNormal(t["median"], t["sigma"]), [])
    return _choice(where, table)


def _uniform(where: str, t: dict, base_value: Any):
    if "relative" in t:
        if "low" in t or "high" in t:
            return None, [Problem(f"{where}.relative", t["relative"], "relative, or low and "
                                  "high", "give the bounds either relative to the base value "
                                  "or as low and high, not both")]
        r = t["relative"]
        if not 0 < r:
            return None, [Problem(f"{where}.relative", r, "> 0 (e.g. 0.2 for +-20 %)",
                                  "the relative half-width must be positive")]
        if not _number(base_value) or base_value == 0:
            return None, [Problem(f"{where}.relative", r, "low and high", "the base value is "
                                  f"{base_value!r}: relative bounds need a non-zero number")]
        lo, hi = sorted((base_value * (1 - r), base_value * (1 + r)))
        return Uniform(float(lo), float(hi)), []
    missing = [p for p in ("low", "high") if p not in t]
    if missing:
        return None, [Problem(f"{where}.{p}", "(missing)", "a number", "the uniform "
                              "distribution needs low and high (or relative)") for p in missing]
    if not t["low"] < t["high"]:
        return None, [Problem(f"{where}.low", t["low"], f"< high = {t['high']!r}",
                              "low must be below high")]
    return Uniform(t["low"], t["high"]), []


def _normal(where: str, t: dict):
    from scipy.special import ndtr

    out = []
    if not t["std"] > 0:
        out.append(Problem(f"{where}.std", t["std"], "> 0", "the standard deviation must be "
                           "positive"))
    lo, hi = t.get("low", -math.inf), t.get("high", math.inf)
    if not lo < hi:
        out.append(Problem(f"{where}.low", lo, f"< high = {hi!r}", "low must be below high"))
    if out:
        return None, out
    mass = float(ndtr((hi - t["mean"]) / t["std"]) - ndtr((lo - t["mean"]) / t["std"]))
    if not mass > 1e-12:
        return None, [Problem(f"{where}.low", lo, "bounds that keep some probability",
                              f"the bounds [{lo!r}, {hi!r}] hold a probability of {mass:.3g} "
                              f"of N({t['mean']!r}, {t['std']!r}^2): nothing to draw from")]
    return Normal(t["mean"], t["std"], lo, hi), []


def _choice(where: str, table: dict):
    values = table["values"]
    if not isinstance(values, list) or not values:
        return None, [Problem(f"{where}.values", values, "a non-empty list",
                              "a choice needs at least one value")]
    weights = table.get("weights")
    if weights is None:
        return Choice(tuple(values)), []
    if not isinstance(weights, list) or len(weights) != len(values) \
            or not all(_number(w) and w >= 0 for w in weights) or not sum(weights) > 0:
        return None, [Problem(f"{where}.weights", weights, f"{len(values)} numbers >= 0 with a "
                              "positive sum, one per value", "invalid weights")]
    return Choice(tuple(values), tuple(float(w) for w in weights)), []


def from_dict(data: dict) -> Distribution:
    """The distribution of a canonical ``to_dict()`` record (the store's attrs)."""
    name = data["dist"]
    if name == "uniform":
        return Uniform(data["low"], data["high"])
    if name == "normal":
        return Normal(data["mean"], data["std"], data.get("low", -math.inf),
                      data.get("high", math.inf))
    if name == "lognormal":
        return LogNormal(data["median"], data["sigma"])
    return Choice(tuple(data["values"]),
                  tuple(data["weights"]) if data.get("weights") is not None else None)


__all__ = ["DISTRIBUTIONS", "Uniform", "Normal", "LogNormal", "Choice", "Distribution",
           "draw", "key_stream", "parse", "from_dict"]
