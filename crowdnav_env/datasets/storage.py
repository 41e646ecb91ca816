"""Minari's hdf5 storage with reading errors turned into one clear error naming the file."""

from __future__ import annotations

import pathlib
from collections.abc import Iterable, Iterator
from typing import Any

import gymnasium as gym
from minari.dataset._storages.hdf5_storage import HDF5Storage

from crowdnav_env.datasets.layout import HDF5_FILE, REGENERATE, DatasetIntegrityError


def read_error(where: str, data_path: pathlib.Path, e: Exception) -> DatasetIntegrityError:
    """The error for a failed read of a dataset's hdf5 file."""
    return DatasetIntegrityError(
        f"{where}: reading {data_path / HDF5_FILE} failed ({type(e).__name__}: {e}): the file is "
        "corrupt or not this dataset's; " + REGENERATE
    )


class CheckedHDF5Storage(HDF5Storage):
    """An ``HDF5Storage`` whose episode reads raise :class:`DatasetIntegrityError` (naming the
    dataset and its file) instead of raw h5py / decoding errors.

    :param label: how messages name the dataset.
    """

    def __init__(
        self,
        data_path: pathlib.Path,
        observation_space: gym.Space,
        action_space: gym.Space,
        jpeg_encoding: bool = True,
        label: str = "demonstration dataset",
    ) -> None:
        super().__init__(data_path, observation_space, action_space, jpeg_encoding)
        self.label = label

    def get_episodes(self, episode_indices: Iterable[int]) -> Iterator[dict]:
        episodes = iter(super().get_episodes(episode_indices))
        while True:
            try:
                episode = next(episodes)
            except StopIteration:
                return
            except Exception as e:
                raise read_error(self.label, self.data_path, e) from e
            yield episode

    def get_episode_metadata(self, episode_indices: Iterable[int]) -> Iterable[dict[str, Any]]:
        try:
            return list(super().get_episode_metadata(episode_indices))
        except Exception as e:
            raise read_error(self.label, self.data_path, e) from e
