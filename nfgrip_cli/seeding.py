"""One ``--seed`` drives every random draw, through independent named streams.

``streams(seed, *key)`` spawns a :class:`numpy.random.SeedSequence` keyed by the seed and any extra
integers (a scenario's own seed, a run index) into one generator per purpose, so adding draws to one
purpose never shifts another's.
"""

from __future__ import annotations

import numpy as np

STREAMS = ("exploration", "disturbances", "sensor_noise", "shuffle", "operator")


def streams(seed: int, *key: int) -> dict[str, np.random.Generator]:
    root = np.random.SeedSequence([int(seed), *[int(k) for k in key]])
    return {name: np.random.default_rng(child) for name, child in zip(STREAMS, root.spawn(len(STREAMS)), strict=True)}
