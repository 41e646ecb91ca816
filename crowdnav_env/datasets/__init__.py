"""Demonstration datasets (Minari, hdf5): generate them with an expert, find and load them back."""

from crowdnav_env.datasets.datasets import (
    DEMOS_DIR,
    DatasetExistsError,
    GenerationInterrupted,
    dataset_info,
    default_dataset_id,
    episode_plans,
    episode_seed,
    generate_demonstrations,
    list_demonstrations,
    load_demonstrations,
    minari_root,
    record_episode,
    search_roots,
)

__all__ = [
    "DEMOS_DIR",
    "DatasetExistsError",
    "GenerationInterrupted",
    "dataset_info",
    "default_dataset_id",
    "episode_plans",
    "episode_seed",
    "generate_demonstrations",
    "list_demonstrations",
    "load_demonstrations",
    "minari_root",
    "record_episode",
    "search_roots",
]
