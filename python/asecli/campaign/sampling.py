"""Counter-based sampling: the values of sample k come from (seed, k) alone (and, in a
grid campaign, its grid point from k alone).

Sample k's generator is ``PCG64(SeedSequence(seed, spawn_key=(k,)))``, the k-th child
that ``SeedSequence(seed).spawn`` would give, so a sample is recomputed by itself without
drawing the ones before it, and no worker, order or count of workers enters. Each
dispersed parameter takes one variate, in the order of the campaign file: a standard
normal for ``normal``, U[0, 1) for ``uniform``.

Draws are not truncated: a value the model loader refuses (a stiffness <= 0, a mass
matrix that is not positive definite) or a freeplay <= 0 makes that sample "failed"
with the loader's message, so the failure count is visible in the summary.
"""
from __future__ import annotations

import numpy as np

__all__ = ["generator", "draw", "grid_values", "sample_values"]


def generator(seed: int, k: int) -> np.random.Generator:
    """The random generator of sample ``k`` of a campaign seeded ``seed``."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(k,))))


def draw(campaign, k: int) -> list:
    """The raw variates of sample ``k``, one per dispersed parameter (see the module)."""
    rng = generator(campaign.seed, k)
    return [float(rng.standard_normal() if d.kind == "normal" else rng.random())
            for d in campaign.disperse]


def grid_values(campaign, k: int) -> dict:
    """{axis: value} of grid point ``k``: the k-th point of the Cartesian product of the
    axes in row-major order (the first axis varies slowest, the last fastest)."""
    if not campaign.grid:
        return {}
    index = np.unravel_index(k, tuple(len(a.values) for a in campaign.grid))
    return {a.name: a.values[int(i)] for a, i in zip(campaign.grid, index)}


def sample_values(campaign, k: int) -> dict:
    """{parameter: value} of sample ``k`` (SI for model keys; freeplay_deg in degrees):
    its grid point's values, then its draws of the dispersed parameters."""
    if not (isinstance(k, int) and not isinstance(k, bool) and 0 <= k < campaign.samples):
        from ..errors import InvalidInput

        raise InvalidInput(f"sample {k!r}: must be an integer in 0..{campaign.samples - 1}")
    return {**grid_values(campaign, k),
            **{d.name: d.value(x) for d, x in zip(campaign.disperse, draw(campaign, k))}}
