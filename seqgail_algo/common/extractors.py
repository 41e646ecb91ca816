"""SB3 features extractors for CrowdNav's dict observations (BC's and GAIL's
``"MultiInputPolicy"``)."""

from __future__ import annotations

import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from seqgail_algo.common.observations import packed_layout
from seqgail_algo.common.recurrent import ImageEncoder


class CostmapExtractor(BaseFeaturesExtractor):
    """The vector as it is, beside the costmap through the recurrent learners' small CNN
    (:class:`~seqgail_algo.common.recurrent.ImageEncoder`).

    :param observation_space: CrowdNav's dict space (``"vector"`` and ``"costmap"``).
    :param image_features: the CNN's outputs.
    """

    def __init__(self, observation_space: spaces.Dict, image_features: int = 32) -> None:
        _, image = packed_layout(observation_space)
        if image is None:
            raise ValueError(
                f"CostmapExtractor needs CrowdNav's dict space, got {observation_space}"
            )
        d, c, _, _ = image
        super().__init__(observation_space, features_dim=d + image_features)
        self.encoder = ImageEncoder(c, image_features)

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        return th.cat([observations["vector"], self.encoder(observations["costmap"])], -1)
