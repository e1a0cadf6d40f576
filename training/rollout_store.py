"""Episode scratch files and the atomic Minari dataset write of expert rollouts."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from planners.atomic import atomic_path
from planners.errors import DatasetExistsError, InvalidParameterError, MissingDependencyError
from training.rollout_episode import INFO_KEYS, STRING_INFO_KEYS, EpisodeRecord

_FIELDS = ("observations", "actions", "infos")
#: File name of the dataset card beside Minari's ``data/`` folder.
CARD_FILE = "README.md"
#: Metadata key of the dataset card's JSON form (``MinariDataset.storage.metadata``).
CARD_KEY = "dataset_card"


def require_minari() -> Any:
    """Import minari (with h5py) or raise :class:`MissingDependencyError`."""
    try:
        import h5py  # noqa: F401
        import minari
    except ImportError as exc:
        raise MissingDependencyError(
            f"recording datasets needs minari with h5py ({exc}); pip install 'dmg-gym[data]'"
        ) from exc
    return minari


def dataset_dir(dataset_id: str) -> Path:
    """Folder of a Minari dataset id under ``$MINARI_DATASETS_PATH`` (or ``~/.minari``)."""
    minari = require_minari()
    from minari.dataset.minari_dataset import parse_dataset_id

    try:
        parse_dataset_id(dataset_id)
    except (ValueError, TypeError) as exc:  # minari raises TypeError without "-v<version>"
        raise InvalidParameterError(
            f"--dataset-id {dataset_id!r} is malformed: use (namespace/)name-v<version>, "
            "e.g. dmg-gym/stairs-in-hand-expert-v0"
        ) from exc
    del minari
    from minari.storage.datasets_root_dir import get_dataset_path

    return Path(get_dataset_path(dataset_id))


def scratch_dir(dataset_id: str) -> Path:
    """Folder of the finished episodes of an unfinished run (kept for ``--resume``)."""
    final = dataset_dir(dataset_id)
    return final.parent / f".{final.name}.partial"


def save_episode(folder: Path, rec: EpisodeRecord) -> None:
    """Write one episode to ``folder/episode_<i>.npz`` (+ summary JSON) atomically."""
    arrays: dict[str, Any] = {
        "rewards": rec.rewards,
        "terminations": rec.terminations,
        "truncations": rec.truncations,
    }
    for f in _FIELDS:
        for k, v in getattr(rec, f).items():
            arrays[f"{f}/{k}"] = v
    meta = json.dumps({"index": rec.index, "seed": rec.seed, "summary": rec.summary})
    arrays["meta"] = np.frombuffer(meta.encode(), dtype=np.uint8)
    final = folder / f"episode_{rec.index:06d}.npz"
    with atomic_path(final, suffix=".tmp") as tmp, tmp.open("wb") as fh:
        np.savez(fh, **arrays)


def load_episode(path: Path) -> EpisodeRecord:
    """Read an episode written by :func:`save_episode`."""
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(z["meta"].tobytes().decode())
        parts: dict[str, dict[str, Any]] = {f: {} for f in _FIELDS}
        for key in z.files:
            head, _, sub = key.partition("/")
            if head in parts:
                parts[head][sub] = z[key]
        return EpisodeRecord(
            index=int(meta["index"]),
            seed=int(meta["seed"]),
            observations=parts["observations"],
            actions=parts["actions"],
            rewards=z["rewards"],
            terminations=z["terminations"],
            truncations=z["truncations"],
            infos=parts["infos"],
            summary=meta["summary"],
        )


def open_scratch(dataset_id: str, config: dict[str, Any], resume: bool) -> dict[int, EpisodeRecord]:
    """Prepare the scratch folder; with ``resume``, the finished episodes of the same config.

    Without ``resume`` an old scratch folder is removed first. Episodes recorded with
    other info keys than :data:`~training.rollout_episode.INFO_KEYS` (an older version)
    are not reused: they run again.

    Raises:
        InvalidParameterError: ``resume`` but the scratch folder holds another run's config.
    """
    folder = scratch_dir(dataset_id)
    cfg_path = folder / "config.json"
    done: dict[int, EpisodeRecord] = {}
    if folder.is_dir() and resume and cfg_path.is_file():
        old = json.loads(cfg_path.read_text())
        if {k: v for k, v in old.items() if k != "episodes"} != {
            k: v for k, v in config.items() if k != "episodes"
        }:
            raise InvalidParameterError(
                f"--resume: the unfinished run of {dataset_id!r} used {old}; rerun with the "
                "same --env/--object/--task/--seed, or without --resume to start over"
            )
        for p in sorted(folder.glob("episode_*.npz")):
            rec = load_episode(p)
            if set(rec.infos) == set(INFO_KEYS):  # else recorded by an older version: rerun
                done[rec.index] = rec
    elif folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True, exist_ok=True)
    cfg_path.write_text(json.dumps(config, sort_keys=True))
    return done


def check_free(dataset_id: str, overwrite: bool) -> Path:
    """The dataset's folder; refuses an existing one unless ``overwrite``.

    Raises:
        DatasetExistsError: The dataset exists and ``overwrite`` is false.
    """
    final = dataset_dir(dataset_id)
    if final.exists() and not overwrite:
        raise DatasetExistsError(
            f"dataset {dataset_id!r} exists already at {final}; choose another --dataset-id, "
            "or pass --overwrite to replace it (--resume continues an interrupted run)"
        )
    return final


def missing_parents(path: Path) -> list[Path]:
    """The folders above ``path`` (and ``path``) that do not exist yet, deepest first."""
    out: list[Path] = []
    for p in (path, *path.parents):
        if p.exists():
            break
        out.append(p)
    return out


def discard_scratch(dataset_id: str, made: list[Path] | None = None) -> None:
    """Remove the scratch folder of ``dataset_id`` and the empty folders a run ``made``.

    Args:
        dataset_id: Minari id.
        made: Folders the run created (:func:`missing_parents` before it started), removed
            when empty, deepest first.
    """
    shutil.rmtree(scratch_dir(dataset_id), ignore_errors=True)
    _remove_empty(made or [])


def _remove_empty(folders: list[Path]) -> None:
    """Remove each folder that is empty (others hold another dataset or are gone)."""
    for p in folders:
        with contextlib.suppress(OSError):
            p.rmdir()


def minari_infos(infos: dict[str, Any]) -> dict[str, Any]:
    """An episode's info arrays as Minari's HDF5 storage takes them.

    h5py has no conversion for numpy ``str_`` arrays; Minari stores a list of Python
    ``str`` as variable-length UTF-8 strings (read back as ``bytes``, see
    :func:`decode_strings`).
    """
    return {
        k: [str(x) for x in v] if k in STRING_INFO_KEYS or np.asarray(v).dtype.kind == "U" else v
        for k, v in infos.items()
    }


def decode_strings(values: Any) -> list[str]:
    """A string info array of a loaded Minari episode (UTF-8 ``bytes``) as ``str``.

    Example: ``decode_strings(episode.infos["failure"])`` gives ``["", "", "drop"]``.
    """
    return [v.decode("utf-8") if isinstance(v, bytes) else str(v) for v in np.asarray(values)]


def write_dataset(
    dataset_id: str,
    env_id: str,
    records: list[EpisodeRecord],
    overwrite: bool,
    env_kwargs: dict[str, Any] | None = None,
    card: dict[str, Any] | None = None,
    card_text: str | None = None,
    **meta: Any,
) -> Path:
    """Write the episodes (in order) as a Minari dataset: temp folder, then rename.

    The info keys of :data:`~training.rollout_episode.STRING_INFO_KEYS` are stored as
    UTF-8 strings (:func:`minari_infos`); Minari reads them back as ``bytes``
    (:func:`decode_strings`).

    Args:
        dataset_id: Minari id.
        env_id: Env id stored as the dataset's env spec (made once for the spaces).
        env_kwargs: Keyword arguments of the env (object, task), kept in the spec so that
            ``recover_environment`` makes the same env.
        records: Episodes in episode order.
        overwrite: Replace an existing dataset.
        card: The dataset card's JSON form, kept in the metadata under :data:`CARD_KEY`.
        card_text: The dataset card in Markdown, written to :data:`CARD_FILE` beside
            Minari's ``data/`` folder.
        **meta: ``algorithm_name``, ``description``, ``author``... of the metadata.

    Returns:
        The dataset folder.
    """
    require_minari()
    import gymnasium as gym
    from minari.data_collector.episode_buffer import EpisodeBuffer
    from minari.dataset.minari_storage import MinariStorage
    from minari.namespace import create_namespace, list_local_namespaces
    from minari.utils import _generate_dataset_metadata

    final = check_free(dataset_id, overwrite)
    from minari.dataset.minari_dataset import parse_dataset_id

    namespace = parse_dataset_id(dataset_id)[0]
    env = gym.make(env_id, **(env_kwargs or {}))
    made = missing_parents(final.parent)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=final.parent, prefix=f".{final.name}.tmp-"))
    try:
        images = image_keys(env.observation_space)
        storage = MinariStorage.new(
            tmp / "data",
            observation_space=env.observation_space,
            action_space=env.action_space,
            env_spec=env.spec,
            data_format="hdf5",
            **_lossless_images(MinariStorage.new, images),
        )
        with warnings.catch_warnings():  # permalink/email/eval_env hints of minari
            warnings.simplefilter("ignore", UserWarning)
            metadata = _generate_dataset_metadata(
                dataset_id,
                env.spec,
                None,
                meta.get("algorithm_name"),
                meta.get("author"),
                None,
                meta.get("code_permalink"),
                None,
                None,
                None,
                100,
                meta.get("description"),
                meta.get("requirements"),
            )
        if card is not None:
            metadata[CARD_KEY] = card
        storage.update_metadata(metadata)
        storage.update_episodes(
            EpisodeBuffer(
                id=i,
                seed=r.seed,
                observations=without_images(r.observations, images),
                actions=r.actions if isinstance(r.actions, np.ndarray) else dict(r.actions),
                rewards=list(r.rewards),
                terminations=list(r.terminations),
                truncations=list(r.truncations),
                infos=minari_infos(r.infos),
            )
            for i, r in enumerate(records)
        )
        if images:
            write_images(tmp / "data", records, images)
            storage.update_metadata({"dataset_size": storage.get_size()})
        if card_text is not None:
            (tmp / CARD_FILE).write_text(card_text, encoding="utf-8")
        os.chmod(tmp, 0o755)
        if namespace is not None and namespace not in list_local_namespaces():
            create_namespace(namespace)
        if final.exists():
            old = final.parent / f".{final.name}.old-{os.getpid()}"
            os.replace(final, old)
            os.replace(tmp, final)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_empty(made)
        raise
    finally:
        env.close()
    return final


# --- camera images (obs_mode rgb / rgbd) ---------------------------------------------------
#: gzip level of the image datasets (on 128 x 128 colour frames 4 packs to 16 %, level 9 to
#: 15 % in twice the time).
IMAGE_GZIP_LEVEL = 4
#: The HDF5 file of a Minari dataset's ``data/`` folder (minari's hdf5 storage).
_HDF5_FILE = "main_data.hdf5"


def image_keys(observation_space: Any) -> tuple[str, ...]:
    """The camera image keys of an observation space (none in ``obs_mode="state"``)."""
    from dmg_gym.envs.common.cameras import ALL_IMAGE_KEYS

    keys = getattr(observation_space, "spaces", {})
    return tuple(k for k in ALL_IMAGE_KEYS if k in keys)


def without_images(observations: dict[str, Any], images: tuple[str, ...]) -> dict[str, Any]:
    """``observations`` without the keys in ``images`` (those :func:`write_images` stores)."""
    return {k: v for k, v in observations.items() if k not in images}


def _lossless_images(new: Any, images: tuple[str, ...]) -> dict[str, Any]:
    """``MinariStorage.new`` kwargs that keep the image spaces lossless (none without images).

    Minari (0.5.4) JPEG-encodes ``uint8`` image spaces by default (lossy) and offers no
    HDF5 compression; ``jpeg_encoding=False`` (where it exists) keeps its decoder from
    reading the arrays of :func:`write_images` as JPEG.
    """
    import inspect

    if not images or "jpeg_encoding" not in inspect.signature(new).parameters:
        return {}
    return {"jpeg_encoding": False}


def write_images(data_path: Path, records: list[EpisodeRecord], images: tuple[str, ...]) -> None:
    """Store the image observations of ``records`` into the Minari HDF5 file, gzip-compressed.

    Each key is an ``episode_<i>/observations/<key>`` dataset as Minari writes the others,
    so ``minari.load_dataset(...).iterate_episodes()`` returns the same arrays; one chunk
    per frame, byte shuffle and gzip (:data:`IMAGE_GZIP_LEVEL`), lossless for the ``uint8``
    colour and ``float32`` depth images alike.
    """
    import h5py

    path = data_path / _HDF5_FILE
    if not path.is_file():
        raise FileNotFoundError(f"no Minari HDF5 file at {path}: the minari version changed?")
    with h5py.File(path, "a") as fh:
        for i, rec in enumerate(records):
            group = fh[f"episode_{i}/observations"]
            for key in images:
                frames = np.ascontiguousarray(rec.observations[key])
                group.create_dataset(
                    key,
                    data=frames,
                    chunks=(1, *frames.shape[1:]),
                    compression="gzip",
                    compression_opts=IMAGE_GZIP_LEVEL,
                    shuffle=True,
                )
