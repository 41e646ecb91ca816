"""The FCN baseline's settings: one frozen, validated :class:`FCNConfig` of four parts; and
those of our FCN on the UPO scans (:mod:`seqgail_algo.fcn.scan_fcn`), :class:`ScanFCNConfig`.

>>> FCNConfig.from_kwargs(n_epochs=2).training.n_epochs
2
"""

from __future__ import annotations

from dataclasses import dataclass

from seqgail_algo.common.config import ConfigPart, Flag, Int, LearnerConfig, Real, setting


@dataclass(frozen=True)
class Training(ConfigPart):
    """The supervised passes over the demonstrations' costmap images."""

    learning_rate: float = setting(1e-3, Real(0, low_open=True), "Adam step size")
    batch_size: int = setting(64, Int(1), "images per gradient step")
    n_epochs: int = setting(10, Int(1), "maximum passes over the training images")
    val_fraction: float = setting(
        0.1,
        Real(0, 1, high_open=True),
        "fraction of the episodes held out for early stopping (0: none)",
    )
    patience: int = setting(3, Int(1), "epochs without a lower validation loss before stopping")
    max_episodes: int | None = setting(
        None, Int(1, optional=True), "use only the first demonstrations (None: all)"
    )
    flip_augment: bool = setting(
        True, Flag(), "also train on the mirror images (y -> -y), the frame's symmetry"
    )


@dataclass(frozen=True)
class Labels(ConfigPart):
    """The path labels the network learns to paint."""

    label_radius: int = setting(
        0, Int(0), "thickness of the path labels in cells (0 = a one-cell line)"
    )
    pos_weight: float | None = setting(
        None,
        Real(0, low_open=True, none="sqrt(negative / positive) of the training labels"),
        "BCE weight of path cells",
    )


@dataclass(frozen=True)
class Network(ConfigPart):
    """The fully convolutional network."""

    width: int = setting(
        16, Int(1), "network channels at full resolution (twice that at half resolution)"
    )


@dataclass(frozen=True)
class Following(ConfigPart):
    """How the greedy policy follows the predicted path map."""

    lookahead: float = setting(
        1.5, Real(0, low_open=True), "length of the ray along which each action is scored, m"
    )
    progress_weight: float = setting(
        1e-3,
        Real(0),
        "weight of the goal-distance decrease (m) added to the scores, a tie-breaker",
    )
    safety_margin: float | None = setting(
        None,
        Real(0, none="pure greedy following"),
        "a number (m): also skip the moves whose end or mid point comes closer than robot "
        "radius + margin to a person cell of the costmap moved along its velocity; when every "
        "move is skipped, take the one with the most clearance",
    )


@dataclass(frozen=True)
class FCNConfig(LearnerConfig):
    """Every FCN setting, in four parts (see each part's fields)."""

    learner = "FCN config"

    training: Training = Training()
    labels: Labels = Labels()
    network: Network = Network()
    following: Following = Following()


@dataclass(frozen=True)
class ScanTraining(ConfigPart):
    """The network's size and its passes over the fold's scans."""

    n_epochs: int = setting(30, Int(1), "passes over the training scans")
    batch_size: int = setting(8, Int(1), "scans per gradient step")
    learning_rate: float = setting(2e-3, Real(0, low_open=True), "Adam's step size")
    width: int = setting(16, Int(1), "channels at full resolution (twice that at half)")
    val_share: float = setting(
        0.1,
        Real(0, 1, high_open=True),
        "share of the scans held out to choose the epoch kept (0: the last epoch)",
    )


@dataclass(frozen=True)
class ScanFCNConfig(LearnerConfig):
    """Every setting of our FCN on the UPO scans (one part; the benchmark's budgets name
    them ``scan_fcn.NAME``)."""

    learner = "scan FCN config"

    training: ScanTraining = ScanTraining()


if __name__ == "__main__":
    print(FCNConfig.markdown())
    print(ScanFCNConfig.markdown())
