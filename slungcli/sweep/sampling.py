"""The runs of a sweep: each run's varied values and its seed, by run index.

Everything is a function of the sweep file and the run index alone, never of the worker that
runs it or the order runs finish in (RocketPy #1053: seeds per worker made serial and parallel
runs differ): run k's SeedSequence is the k-th child of `SeedSequence(seed)` (its spawn key is
(k,), whatever the number of runs), split into one child for its `sim.seed` and one for its
random draws.

- grid: the product of the `values` / `range` points, the first key varying slowest;
- random: run k draws each key from its own generator, in the order of `vary`;
- latin-hypercube: `scipy.stats.qmc.LatinHypercube(d, seed=...)`, one point per stratum of
  each key (n strata of width 1/n);
- sobol: `scipy.stats.qmc.Sobol(d, scramble=True, seed=...).random_base2(m)`, n = 2^m;
then each unit coordinate u is mapped through the key's distribution: uniform lo + u (hi - lo),
normal its inverse CDF, values / range the item floor(u n_items).
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from slungcli.sweep.spec import SweepSpec, Vary

SEED_BITS = 32  # sim.seed of each run: a uint32 from the run's SeedSequence


def run_sequence(master: int, k: int) -> np.random.SeedSequence:
    """Run k's SeedSequence: child k of SeedSequence(master) (what .spawn(n)[k] gives)."""
    return np.random.SeedSequence(master, spawn_key=(k,))


def run_seed(master: int, k: int) -> int:
    """Run k's `sim.seed`."""
    seed_child = run_sequence(master, k).spawn(2)[0]
    return int(seed_child.generate_state(1, dtype=np.uint32)[0])


def _draw(v: Vary, rng: np.random.Generator) -> Any:
    if v.kind == "uniform":
        return float(rng.uniform(*v.args))
    if v.kind == "normal":
        return float(rng.normal(*v.args))
    points = v.points
    return points[int(rng.integers(len(points)))]


def _from_unit(v: Vary, u: np.ndarray) -> list[Any]:
    """Unit coordinates in [0, 1) -> the key's values."""
    if v.kind == "uniform":
        lo, hi = v.args
        return [float(x) for x in lo + u * (hi - lo)]
    if v.kind == "normal":
        from scipy.stats import norm

        mean, std = v.args
        # an exact 0 (possible in a scrambled Sobol point) would map to -inf
        clipped = np.clip(u, 2.0**-53, 1.0 - 2.0**-53)
        return [float(x) for x in norm.ppf(clipped, loc=mean, scale=std)]
    points = v.points
    index = np.minimum((u * len(points)).astype(np.int64), len(points) - 1)
    return [points[int(j)] for j in index]


def unit_samples(spec: SweepSpec) -> np.ndarray:
    """(runs, d) points in [0, 1) of a latin-hypercube or sobol sweep."""
    from scipy.stats import qmc

    d = len(spec.vary)
    rng = np.random.default_rng(spec.seed)  # one design for the whole sweep
    if spec.method == "latin-hypercube":
        return qmc.LatinHypercube(d=d, seed=rng).random(spec.runs)
    m = spec.runs.bit_length() - 1
    return qmc.Sobol(d=d, scramble=True, seed=rng).random_base2(m)


def sample_values(spec: SweepSpec) -> list[dict[str, Any]]:
    """Each run's varied values {key: value}, by run index (len = spec.runs)."""
    keys = tuple(v.key for v in spec.vary)  # sim.seed too, when listed
    if spec.method == "grid":
        return [dict(zip(keys, combo, strict=True))
                for combo in itertools.product(*(v.points for v in spec.vary))]
    if spec.method == "random":
        out = []
        for k in range(spec.runs):
            rng = np.random.default_rng(run_sequence(spec.seed, k).spawn(2)[1])
            out.append({v.key: _draw(v, rng) for v in spec.vary})
        return out
    u = unit_samples(spec)
    columns = [_from_unit(v, u[:, j]) for j, v in enumerate(spec.vary)]
    return [{key: columns[j][k] for j, key in enumerate(keys)} for k in range(spec.runs)]
