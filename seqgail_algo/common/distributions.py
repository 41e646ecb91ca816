"""Torch distributions without argument validation, for the hot loops of RL training.

Torch checks every distribution's parameters when it is built (``validate_args`` defaults to
``__debug__``): for the categorical policies of PPO, MaskablePPO and GAIL's generator that is
two constructions per env step and more per gradient step, 10-20% of a CrowdNav PPO job
(``benchmarks/vector_env_throughput.py``). Turning it off changes no number (validation
draws nothing; a same-seed MaskablePPO run gives the same weights, bit for bit) and loses no
error that matters: sampling from NaN probabilities still raises in ``torch.multinomial``.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from torch.distributions import Distribution


@contextmanager
def unvalidated_distributions() -> Iterator[None]:
    """Build torch distributions without validating their arguments inside the block
    (restoring the previous default after it)."""
    before = Distribution._validate_args
    Distribution.set_default_validate_args(False)
    try:
        yield
    finally:
        Distribution.set_default_validate_args(before)
