"""How a SeqGAIL is saved and loaded (:class:`SeqGAILSaving`, its base class): SB3's zip,
written and read by :class:`~seqgail_algo.common.saving.SafeLoadingAlgorithm` without
running code from the file, with the networks as torch state (:data:`TORCH_STATE`; a slim
save keeps the generator's weights only, :data:`SLIM_STATE`) and what is rebuilt left out of
the pickled data (:data:`EXCLUDED`); loading maps the old module paths of trusted zips and
takes the CrowdNav world of the env it is given.
"""

from __future__ import annotations

import io
import os
import pathlib
from collections.abc import Iterable
from typing import Any, TypeVar

import torch as th
from stable_baselines3.common.type_aliases import GymEnv

from crowdnav_env.config import CrowdNavConfig
from seqgail_algo.common.legacy import moved_modules
from seqgail_algo.common.saving import SafeLoadingAlgorithm, attach_spec, spec_names
from seqgail_algo.seqgail.data import World, crowdnav_world
from seqgail_algo.seqgail.policies import SeqGAILPolicy

SelfSaving = TypeVar("SelfSaving", bound="SeqGAILSaving")

#: The modules and optimisers saved as torch state (``_get_torch_save_params``), in order.
TORCH_STATE = ("policy", "policy.optimizer", "rollout_policy", "discriminator", "d_optimizer")
#: What a slim save (``save(path, slim=True)``) keeps of it: the generator, all ``predict``,
#: ``scored_step`` and the planner use. Loading one copies it into the rollout network and
#: builds the discriminator and the optimisers afresh (training more pre-trains D again).
SLIM_STATE = ("policy",)
#: The attribute (saved in the zip's data) telling a load which of the two a file holds.
SLIM = "_saved_slim"

#: What is never pickled into the zip: torch state (above), and what is rebuilt.
EXCLUDED = (
    "rollout_policy",
    "discriminator",
    "d_optimizer",
    "_train_demos",
    "_val_demos",
    "_engine",
    "_val_engine",
    "_sampler",
    "_rng",
)


def excluded_save_params(base: list[str], demonstrations: Any) -> list[str]:
    """SB3's ``base`` exclusions, then :data:`EXCLUDED`, then ``demonstrations`` unless they
    are a Minari id or a path (None too): a dataset object or episodes are not saved."""
    excluded = [*base, *EXCLUDED]
    if not isinstance(demonstrations, str | os.PathLike | type(None)):
        excluded.append("demonstrations")
    return excluded


class SeqGAILSaving(SafeLoadingAlgorithm):
    """:class:`~seqgail_algo.seqgail.SeqGAIL`'s ``save`` / ``load`` (its base class)."""

    demonstrations: Any  # what the model learns from (saved when an id or a path)
    _crowdnav: World | None  # the CrowdNav world it was made (or loaded) in
    rollout_policy: SeqGAILPolicy  # the generator's copy that runs the completions
    _d_pretrained: bool  # the discriminator was pre-trained

    @classmethod
    def load(
        cls: type[SelfSaving],
        path: str | os.PathLike | io.BufferedIOBase,
        env: GymEnv | None = None,
        device: th.device | str = "auto",
        custom_objects: dict[str, Any] | None = None,
        print_system_info: bool = False,
        force_reset: bool = True,
        trusted: bool = False,
        allow_other_world: bool = False,
        **kwargs: Any,
    ) -> SelfSaving:
        """SB3's ``load``, without running code from the file: the zip's pickled entries
        (spaces, policy class, CrowdNav config, schedule) are rebuilt from the plain data
        :meth:`save` also writes (:mod:`seqgail_algo.common.saving`), never unpickled.

        :param allow_other_world: accept an ``env`` whose CrowdNav world (the config's
            :data:`~crowdnav_env.config.WORLD_FIELDS`: scenario, crowd, robot, lattice)
            differs from the one the model was trained in (default: ``ValueError``).
        :param trusted: unpickle the zip's pickled entries, as SB3 does: needed for zips saved
            by earlier versions of this package (their classes' old module paths are
            mapped) or by other code. Unpickling can run any code: only for files you trust.
        :raises ValueError: (unless ``trusted``) the zip holds a pickled entry that its plain
            data does not describe; another world (see ``allow_other_world``).
        """
        with moved_modules():  # the old module paths, for trusted zips of the flat layout
            model = super().load(
                path,
                env,
                device,
                custom_objects,
                print_system_info,
                force_reset,
                trusted=trusted,
                allow_other_world=allow_other_world,
                **kwargs,
            )
        now = crowdnav_world(model.env) if env is not None else None
        if now is not None:
            model._crowdnav = now
        if vars(model).pop(SLIM, False):  # the generator only: the rest starts afresh
            model.rollout_policy.load_state_dict(model.policy.state_dict())
            model._d_pretrained = False
        return model

    def save(
        self,
        path: str | pathlib.Path | io.BufferedIOBase,
        exclude: Iterable[str] | None = None,
        include: Iterable[str] | None = None,
        slim: bool = False,
    ) -> None:
        """SB3's ``save``; ``slim=True`` writes the generator's weights only
        (:data:`SLIM_STATE`: about 0.3 MB instead of 2.2 MB with the default sizes), which
        ``load`` reads as any other file and ``predict`` and the planner need; the
        discriminator, the rollout copy and the Adam moments are left out."""
        self.__dict__[SLIM] = bool(slim)
        try:
            super().save(path, exclude, include)
        finally:
            del self.__dict__[SLIM]

    def _world_trained_in(self) -> CrowdNavConfig | None:
        # _crowdnav also holds the world in zips saved before the shared record (WORLD).
        return None if self._crowdnav is None else self._crowdnav[0]

    def _excluded_save_params(self) -> list[str]:
        excluded = excluded_save_params(super()._excluded_save_params(), self.demonstrations)
        attach_spec(self, excluded)  # the plain data load() rebuilds pickled entries from
        return excluded

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state = SLIM_STATE if vars(self).get(SLIM) else TORCH_STATE
        return [*state, *spec_names(self)], []
