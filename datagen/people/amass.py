"""Read AMASS motion files (.npz) into :class:`~datagen.people.retarget.Motion` records.

Two layouts are understood, both opened with ``allow_pickle=False``:

- SMPL-H (AMASS "SMPL+H G"): ``poses`` (T, 156) = 52 joints x 3 axis-angle (root, 21 body joints,
  15 + 15 hand joints), ``trans`` (T, 3), ``betas``, ``gender``, ``mocap_framerate``.
- SMPL-X stage ii (AMASS "SMPL-X N"): ``root_orient`` (T, 3), ``pose_body`` (T, 63),
  ``pose_hand`` (T, 90, optional), ``trans`` (T, 3), ``mocap_frame_rate``.

Anything else (missing or misshaped key, non-finite values, pickled objects, not an npz) is one
:class:`AmassError` naming the file and the key.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from datagen.people.retarget import Motion


class AmassError(ValueError):
    """An AMASS file that cannot be used; the message names the file and the key."""


def _array(data: np.lib.npyio.NpzFile, key: str, path: Path, shape: tuple, frames: int | None,
           ) -> np.ndarray:
    if key not in data.files:
        raise AmassError(f"{path}: missing key {key!r} (has {', '.join(sorted(data.files))})")
    try:
        arr = data[key]
    except ValueError as exc:  # object arrays need pickle, which we refuse
        raise AmassError(f"{path}: key {key!r} is not a plain numeric array ({exc})") from None
    if arr.dtype.kind not in "fiu":
        raise AmassError(f"{path}: key {key!r} has dtype {arr.dtype}, expected numbers")
    want = ((frames,) if frames is not None else (None,)) + shape
    if arr.ndim != len(want) or any(w is not None and a != w for a, w in zip(arr.shape, want)):
        pretty = "x".join("T" if w is None else str(w) for w in want)
        raise AmassError(f"{path}: key {key!r} has shape {arr.shape}, expected {pretty}")
    arr = arr.astype(np.float64)
    if not np.isfinite(arr).all():
        raise AmassError(f"{path}: key {key!r} has non-finite values")
    return arr


def _scalar(data: np.lib.npyio.NpzFile, keys: tuple[str, ...], path: Path) -> float:
    for key in keys:
        if key in data.files:
            try:
                value = float(np.asarray(data[key]).reshape(-1)[0])
            except (ValueError, IndexError, TypeError):
                raise AmassError(f"{path}: key {key!r} is not a number") from None
            if not np.isfinite(value) or value <= 0:
                raise AmassError(f"{path}: key {key!r} must be a positive frame rate, got {value}")
            return value
    raise AmassError(f"{path}: missing key {keys[0]!r} (the frame rate)")


def load_amass(path: str | Path) -> Motion:
    """Read one AMASS clip; see the module doc for the accepted layouts."""
    path = Path(path)
    try:
        data = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise AmassError(f"{path}: no such file") from None
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise AmassError(f"{path}: not a readable .npz file ({exc})") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise AmassError(f"{path}: a single array, not an AMASS .npz archive")
    with data:
        if "poses" in data.files:
            poses = _array(data, "poses", path, (156,), None)
            frames = len(poses)
            trans = _array(data, "trans", path, (3,), frames)
            fps = _scalar(data, ("mocap_framerate", "mocap_frame_rate"), path)
            root, body, hands = poses[:, :3], poses[:, 3:66], poses[:, 66:156]
            layout = "smplh"
        elif "root_orient" in data.files:
            root = _array(data, "root_orient", path, (3,), None)
            frames = len(root)
            body = _array(data, "pose_body", path, (63,), frames)
            hands = _array(data, "pose_hand", path, (90,), frames) if "pose_hand" in data.files \
                else None
            trans = _array(data, "trans", path, (3,), frames)
            fps = _scalar(data, ("mocap_frame_rate", "mocap_framerate"), path)
            layout = "smplx"
        else:
            raise AmassError(f"{path}: missing key 'poses' (SMPL-H) or 'root_orient' (SMPL-X); "
                             f"has {', '.join(sorted(data.files)) or 'no arrays'}")
        if frames < 1:
            raise AmassError(f"{path}: key {'poses' if layout == 'smplh' else 'root_orient'!r} "
                             "has no frames")
        meta = {"layout": layout, "frames": frames}
        if "gender" in data.files:
            try:
                meta["gender"] = str(np.asarray(data["gender"]).reshape(-1)[0])
            except ValueError:
                raise AmassError(f"{path}: key 'gender' is not a plain string array") from None
    return Motion(root_orient=root, body=body.reshape(frames, 21, 3), trans=trans, fps=fps,
                  hands=None if hands is None else hands.reshape(frames, 30, 3),
                  source=f"amass:{path.name}", meta=meta)
