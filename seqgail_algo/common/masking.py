"""Action masks: reading them from observations, applying them to logits (torch or numpy).

Where CrowdNav keeps its mask in the observation is the env's to say
(:func:`crowdnav_env.detection.mask_slice`); these helpers only apply that slice.
"""

from __future__ import annotations

import numpy as np
import torch as th

#: Logit given to masked actions (finite, so that all-masked rows stay well defined).
MASKED_LOGIT = -1e8


def masks_from_observations(
    observations: th.Tensor, n_actions: int, mask: slice | None
) -> th.Tensor:
    """(..., n) bool allowed actions read from observations (all True without a slice)."""
    if mask is None:
        return th.ones((*observations.shape[:-1], n_actions), dtype=th.bool)
    return observations[..., mask] > 0.5


def apply_mask_numpy(logits: np.ndarray, masks: np.ndarray | None) -> np.ndarray:
    """:func:`apply_mask` on numpy arrays (the same values; for one-row predicts, where each
    torch op costs more than the arithmetic)."""
    if masks is None:
        return logits
    masks = masks | ~masks.any(-1, keepdims=True)
    return np.where(masks, logits, np.float32(MASKED_LOGIT))


def apply_mask(logits: th.Tensor, masks: th.Tensor | None) -> th.Tensor:
    """Logits with disallowed actions pushed to :data:`MASKED_LOGIT` (rows with no allowed
    action are left unmasked)."""
    if masks is None:
        return logits
    masks = masks.to(th.bool)
    masks = masks | ~masks.any(-1, keepdim=True)
    return th.where(masks, logits, th.full_like(logits, MASKED_LOGIT))
