"""One ``--seed`` drives every random draw, through independent named streams.

``streams(seed, *key)`` spawns a :class:`numpy.random.SeedSequence` keyed by the seed and any extra
integers (a scenario's own seed, a run index) into one generator per purpose, so adding draws to one
purpose never shifts another's. ``sequences(seed, *key)`` gives the same children as seed sequences,
for a consumer that spawns further streams of its own (the operator of ``data record`` spawns one set
per attempt: see :func:`nfgrip_cli.plant.operator.attempt_streams`).
"""

from __future__ import annotations

import numpy as np

STREAMS = ("exploration", "disturbances", "sensor_noise", "shuffle", "operator")


def sequences(seed: int, *key: int) -> dict[str, np.random.SeedSequence]:
    root = np.random.SeedSequence([int(seed), *[int(k) for k in key]])
    return dict(zip(STREAMS, root.spawn(len(STREAMS)), strict=True))


def streams(seed: int, *key: int) -> dict[str, np.random.Generator]:
    return {name: np.random.default_rng(child) for name, child in sequences(seed, *key).items()}
