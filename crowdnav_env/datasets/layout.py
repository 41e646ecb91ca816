"""Where datasets live: ids, datasets roots, the shipped ``demos/`` folder and the work folder.

Also the exceptions of the package and the repository's git commit (recorded in metadata).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
from collections.abc import Iterator
from pathlib import Path

#: Shipped datasets, package data of ``crowdnav_env`` (so a wheel carries them):
#: ``crowdnav_env/demos/<namespace>/<name>-vN/data/`` (``demos/`` at the repository's root
#: links to it).
DEMOS_DIR = Path(__file__).resolve().parents[1] / "demos"
#: The source checkout holding this package (``site-packages`` when installed from a wheel).
REPO_DIR = Path(__file__).resolve().parents[2]
#: Hidden folder (under the datasets root) holding unfinished generations.
WORK_DIRNAME = ".crowdnav-work"
#: Version of this package's dataset layout (stored in the metadata).
FORMAT_VERSION = 1


class DatasetExistsError(FileExistsError, ValueError):
    """A dataset with this id already exists (pass ``overwrite=True`` to replace it)."""


class DatasetNotFoundError(FileNotFoundError, ValueError):
    """No dataset with this id or at this path (the message says where it looked)."""


class DatasetIntegrityError(ValueError):
    """A dataset's files are damaged, do not match its metadata (checksum), or lack the
    CrowdNav metadata (the env config) that ties them to a world."""


class DatasetLockedError(RuntimeError, ValueError):
    """Another live process is generating this dataset id (it holds the lock)."""


class GenerationInterrupted(RuntimeError):
    """Raised by an ``on_chunk`` callback to stop a generation (tests use it)."""


def default_dataset_id(scenario: str, policy: str, version: int = 0) -> str:
    """``crowdnav/<scenario>/<policy>-v<version>``."""
    return f"crowdnav/{scenario}/{policy}-v{version}"


def minari_root() -> Path:
    """Minari's datasets folder (``MINARI_DATASETS_PATH`` or ``~/.minari/datasets``)."""
    from minari.storage.datasets_root_dir import get_dataset_path

    return Path(get_dataset_path()).resolve()


def search_roots() -> list[Path]:
    """Where ids are looked up, in order: the shipped ``demos/``, then Minari's path."""
    return [DEMOS_DIR, minari_root()]


@contextlib.contextmanager
def _minari_path(root: Path) -> Iterator[None]:
    """Point Minari at ``root`` (``MINARI_DATASETS_PATH``) for the duration."""
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def _validate_id(dataset_id: str) -> None:
    from minari.dataset.minari_dataset import DATASET_ID_RE

    m = DATASET_ID_RE.fullmatch(dataset_id) if isinstance(dataset_id, str) else None
    if m is None or m.group("version") is None:
        raise ValueError(
            f"malformed dataset id {dataset_id!r}: ids are 'namespace/name-vN', "
            "e.g. 'crowdnav/room/rrtstar-v0'"
        )


#: The episodes file of a Minari hdf5 dataset, in its ``data/`` folder.
HDF5_FILE = "main_data.hdf5"
#: The key of the ``crowdnav`` metadata holding the sha256 of the hdf5 file.
CHECKSUM_KEY = "hdf5_sha256"
#: What to do about a damaged or mismatched dataset (the end of every integrity message).
REGENERATE = (
    "regenerate it (`crowdnav demos generate ... --overwrite`, the command in its metadata's "
    "crowdnav.command), or pass verify='none' to load it unchecked"
)


def hdf5_sha256(data_path: Path) -> str:
    """The sha256 (hex) of a dataset's hdf5 file (``data_path``: its ``data/`` folder)."""
    h = hashlib.sha256()
    with open(data_path / HDF5_FILE, "rb") as f:
        while block := f.read(1 << 20):
            h.update(block)
    return h.hexdigest()


def git_commit() -> str | None:
    """The repository's checked-out commit (read from ``.git``, no git process), or None."""
    try:
        git = REPO_DIR / ".git"
        if git.is_file():  # a worktree: "gitdir: <path>"
            git = Path(git.read_text().split(":", 1)[1].strip())
        head = (git / "HEAD").read_text().strip()
        if not head.startswith("ref:"):
            return head or None
        ref = head.split(":", 1)[1].strip()
        common = git
        if (git / "commondir").is_file():
            common = (git / (git / "commondir").read_text().strip()).resolve()
        for base in (git, common):
            if (base / ref).is_file():
                return (base / ref).read_text().strip()
            packed = base / "packed-refs"
            if packed.is_file():
                for line in packed.read_text().splitlines():
                    if line.endswith(" " + ref):
                        return line.split()[0]
    except (OSError, IndexError):
        pass
    return None


def _write_namespace_files(root: Path, dataset_id: str) -> None:
    """Minari's (empty) namespace metadata files for every level of ``dataset_id``."""
    from minari.namespace import NAMESPACE_METADATA_FILENAME

    parts = dataset_id.split("/")[:-1]
    for i in range(1, len(parts) + 1):
        meta = root.joinpath(*parts[:i]) / NAMESPACE_METADATA_FILENAME
        if not meta.exists():
            meta.write_text("{}")


def _ids_under(root: Path) -> list[str]:
    """Dataset ids (folders holding ``data/``) under a datasets root, hidden folders skipped."""
    found: list[str] = []
    if not root.is_dir():
        return found

    def walk(d: Path, prefix: str) -> None:
        for child in sorted(d.iterdir()):
            if not child.is_dir() or child.name.startswith("."):
                continue
            name = f"{prefix}{child.name}"
            if (child / "data").is_dir():
                found.append(name)
            else:
                walk(child, name + "/")

    walk(root, "")
    return found


def _resolve_path(path: Path) -> Path:
    """The Minari ``data`` folder of a dataset folder, a data folder, or a file in it."""
    if path.is_file():
        path = path.parent
    if (path / "data").is_dir():
        return path / "data"
    if (path / "metadata.json").exists() or (path / "main_data.hdf5").exists():
        return path
    raise DatasetNotFoundError(
        f"no Minari dataset at {path}: expected a dataset folder holding data/metadata.json "
        "and data/main_data.hdf5"
    )
