"""Demonstration datasets (Minari, hdf5): generate them with an expert, find and load them back.

Generation (:func:`generate_demonstrations`, ``crowdnav demos generate``) plays a
:mod:`demonstrator <crowdnav_env.agents.demonstrators>` over scenario seeds of the *training*
split, in parallel processes, and writes a Minari dataset with
``minari.create_dataset_from_buffers``. Loading (:func:`load_demonstrations`) finds an id under
the shipped ``demos/`` folder first (``crowdnav_env/demos``, package data), then under
Minari's datasets path (``MINARI_DATASETS_PATH``, default ``~/.minari/datasets``), or opens a
dataset folder by path.

Layout of one episode of T steps (Minari's convention: one more observation and info than
actions, ``infos[t]`` goes with ``observations[t]``):

===============================  ================  =============================================
key                              shape, dtype      meaning
===============================  ================  =============================================
observations                     (T+1, D) float32  the env's flat observations (reset first)
actions                          (T,) int64        the lattice actions taken
rewards / terminations /         (T,)              as returned by ``env.step``
truncations
infos/scenario_seed              (T+1,) int64      the scenario seed (constant)
infos/robot_position             (T+1, 2) float64  robot position, world coordinates
infos/is_success                 (T+1,) bool       the step that led to obs t reached the goal
infos/collision                  (T+1,) int8       ... collided: 0 none, 1 human, 2 obstacle
infos/min_human_distance         (T+1,) float64    ... smallest gap to a person (inf at reset)
infos/planning_time              (T+1,) float64    s the expert planned at obs t (0 at t = T)
infos/plan_length                (T+1,) int32      points of the plan made at obs t (0 at T)
infos/plan_path                  (T+1, L, 2) f64   that plan, world coordinates, NaN-padded to
                                                   the episode's longest plan L
===============================  ================  =============================================

Plans (the expert's continuous path) vary in length, and Minari infos need one shape per
step, so each plan is padded with NaN to the longest plan of its episode, with its length
alongside; :func:`episode_plans` gives back the list of unpadded (n_t, 2) arrays. Episode
metadata (``dataset.storage.get_episode_metadata``) holds ``seed`` and
``options = {"scenario_seed": s}`` (reset with ``env.reset(options=...)`` to replay it),
``scenario`` (the family) and ``metrics`` (the env's ``episode_metrics`` as JSON, non-finite
numbers as strings such as ``"nan"``). Episodes were played after
``env.reset(seed=s, options={"scenario_seed": s})``. Dataset
metadata holds Minari's keys (``algorithm_name``, ``env_spec``, ``code_permalink``,
``requirements``) and ``crowdnav``: the demonstrator's name, factory, arguments and metadata
(weights, planner settings), the full env config, seeds, code version and git commit, the
command and arguments (:func:`dataset_info` returns it).

Interruptions: every finished chunk of seeds is saved under ``<root>/.crowdnav-work/<id>/``
(a hidden folder Minari ignores) with a hash of the configuration; rerunning the same
generation reuses them (a different configuration is refused), the dataset is built in that
folder and only then moved to ``<root>/<id>`` with ``os.replace``, so a half-written dataset
never sits under its final id. An OS lock (``fcntl.flock``) on a ``<id>.lock`` file next to
the work folder stops two generations of one id from running at once (the OS releases it when
its process exits, so a leftover file never blocks). The finished hdf5 file's sha256 is recorded
in the metadata (``crowdnav.hdf5_sha256``) and checked on loading, binding the episodes to their
metadata.

Modules: :mod:`~crowdnav_env.datasets.layout` (ids, roots, paths),
:mod:`~crowdnav_env.datasets.request` (validated arguments, configuration hash),
:mod:`~crowdnav_env.datasets.work` (the resumable work folder),
:mod:`~crowdnav_env.datasets.recording` (playing episodes and chunks of seeds),
:mod:`~crowdnav_env.datasets.chunks` (running the chunks on a backend of
:mod:`crowdnav_parallel`: worker processes or Ray tasks),
:mod:`~crowdnav_env.datasets.build` (the Minari dataset, compression, moving it into place),
:mod:`~crowdnav_env.datasets.generate` (:func:`generate_demonstrations`) and
:mod:`~crowdnav_env.datasets.load` (loading, listing, reading episodes).
"""

from crowdnav_env.datasets.build import record_checksum
from crowdnav_env.datasets.generate import generate_demonstrations
from crowdnav_env.datasets.layout import (
    DEMOS_DIR,
    DatasetExistsError,
    DatasetIntegrityError,
    DatasetLockedError,
    DatasetNotFoundError,
    GenerationInterrupted,
    default_dataset_id,
    minari_root,
    search_roots,
)
from crowdnav_env.datasets.load import (
    dataset_info,
    episode_plans,
    episode_seed,
    list_demonstrations,
    load_demonstrations,
)
from crowdnav_env.datasets.recording import record_episode

__all__ = [
    "DEMOS_DIR",
    "DatasetExistsError",
    "DatasetIntegrityError",
    "DatasetLockedError",
    "DatasetNotFoundError",
    "GenerationInterrupted",
    "dataset_info",
    "default_dataset_id",
    "episode_plans",
    "episode_seed",
    "generate_demonstrations",
    "list_demonstrations",
    "load_demonstrations",
    "minari_root",
    "record_checksum",
    "record_episode",
    "search_roots",
]
