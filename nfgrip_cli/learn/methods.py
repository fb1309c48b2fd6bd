"""The training methods by name: the one registry of nfgrip's learners (pure Python, read by the file
schema too).

An on-line learner is a module with a factory ``fn(config) -> OnlineLearner`` (a
:class:`~nfgrip_cli.learn.train.TrainingConfig` in, a learner on :mod:`.online.loop` out) and one line in
:data:`ONLINE`: its method name, the training file's block of constants it reads (``reinforcement``:
GARIC's, ``limiter``: the limiter's) and where its factory is. ``nfgrip train --method NAME``, the
training file's ``method:``, checkpoints and resumes then work for it.
"""

from __future__ import annotations

ONLINE: dict[str, tuple[str, str]] = {
    "reinforcement": ("reinforcement", "nfgrip_cli.learn.garic:from_config"),
    "hybrid": ("reinforcement", "nfgrip_cli.learn.garic:from_config"),
    "limiter": ("limiter", "nfgrip_cli.learn.limiter:from_config"),
    "critic-only": ("reinforcement", "nfgrip_cli.learn.baselines:critic_only"),
}
"""on-line method -> (the training file's block it reads, ``module:factory`` of its learner)"""

METHODS: tuple[str, ...] = ("supervised", *ONLINE)
"""every method ``nfgrip train`` knows: supervised learning from demonstrations, and the on-line ones"""


def block_of(method: str) -> str | None:
    """The training file's block an on-line method reads (None: supervised)."""
    return ONLINE[method][0] if method in ONLINE else None
