"""The learners' dependencies, the ``algos`` extra: torch, Stable-Baselines3 and sb3-contrib.

``pip install crowdnav-seqgail`` gives the env, the shipped datasets and the command line's env
commands; the learners (and ``crowdnav train|evaluate|benchmark|tune``) need
``pip install 'crowdnav-seqgail[algos]'``. Without it they raise :class:`AlgosNotInstalled`
naming that command, not ``No module named 'torch'``.
"""

from __future__ import annotations

import importlib.util

from gymnasium.error import DependencyNotInstalled

#: The install command of the learners' extra.
INSTALL_HINT = "pip install 'crowdnav-seqgail[algos]'"
#: The top-level modules the extra installs.
ALGOS_MODULES = ("torch", "stable_baselines3", "sb3_contrib")


class AlgosNotInstalled(DependencyNotInstalled, ValueError):
    """The learners' extra is not installed (a ``ValueError`` too, so that the command line
    prints its one line, as it does for the Ray backend's missing ``ray``)."""


def missing_algos() -> list[str]:
    """The modules of :data:`ALGOS_MODULES` that are not installed (none are imported)."""
    return [name for name in ALGOS_MODULES if importlib.util.find_spec(name) is None]


def algos_message(missing: list[str]) -> str:
    return (
        f"the learners (seqgail_algo; crowdnav train, evaluate, benchmark and tune) need "
        f"{', '.join(missing)}, which {'is' if len(missing) == 1 else 'are'} not installed: "
        f"{INSTALL_HINT}"
    )


def require_algos() -> None:
    """:class:`AlgosNotInstalled` unless torch, Stable-Baselines3 and sb3-contrib import."""
    missing = missing_algos()
    if missing:
        raise AlgosNotInstalled(algos_message(missing))


def as_algos_error(error: ModuleNotFoundError) -> Exception:
    """:class:`AlgosNotInstalled` when ``error`` is a missing module of the extra, else
    ``error`` itself."""
    root = (error.name or "").split(".")[0]
    if root in ALGOS_MODULES:
        return AlgosNotInstalled(algos_message(missing_algos() or [root]))
    return error
