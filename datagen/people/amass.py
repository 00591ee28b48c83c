"""Read AMASS motion files (.npz) into :class:`~datagen.people.retarget.Motion` records.

Two layouts are understood, both opened with ``allow_pickle=False``:

- SMPL-H (AMASS "SMPL+H G"): ``poses`` (T, 156) = 52 joints x 3 axis-angle (root, 21 body joints,
  15 + 15 hand joints), ``trans`` (T, 3), ``betas``, ``gender``, ``mocap_framerate``.
- SMPL-X stage ii (AMASS "SMPL-X N"): ``root_orient`` (T, 3), ``pose_body`` (T, 63),
  ``pose_hand`` (T, 90, optional), ``trans`` (T, 3), ``mocap_frame_rate``.

Anything else (missing or misshaped key, non-finite or absurd values, pickled objects, an empty
or damaged file, not an npz) is one :class:`AmassError` naming the file and the key.
"""

from __future__ import annotations

import zipfile
import zlib
from pathlib import Path

import numpy as np

from datagen.people.retarget import MAX_ANGLE_RAD, Motion, largest_angle


class AmassError(ValueError):
    """An AMASS file that cannot be used; the message names the file and the key."""


# What reading a member of a damaged archive raises (a bad CRC, a cut deflate stream, a short
# read); ValueError is also what numpy raises for an object array, which needs pickle.
MEMBER_ERRORS = (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error)

# Sanity bounds, far outside any real clip (joint angles: retarget.MAX_ANGLE_RAD): a mocap volume
# spans metres. Beyond them a finite value is corrupt, and left alone it would put the body
# kilometres away or make the frame time meaningless.
MAX_TRANS_M = 1000.0
MAX_FPS = 10000.0


def _read(data: np.lib.npyio.NpzFile, key: str, path: Path) -> np.ndarray:
    try:
        return data[key]
    except MEMBER_ERRORS as exc:
        raise AmassError(f"{path}: key {key!r} is not a readable plain array "
                         f"({type(exc).__name__}: {exc})") from None


def _array(data: np.lib.npyio.NpzFile, key: str, path: Path, shape: tuple, frames: int | None,
           ) -> np.ndarray:
    if key not in data.files:
        raise AmassError(f"{path}: missing key {key!r} (has {', '.join(sorted(data.files))})")
    arr = _read(data, key, path)
    if arr.dtype.kind not in "fiu":
        raise AmassError(f"{path}: key {key!r} has dtype {arr.dtype}, expected numbers")
    want = ((frames,) if frames is not None else (None,)) + shape
    if arr.ndim != len(want) or any(w is not None and a != w for a, w in zip(arr.shape, want)):
        pretty = "x".join("T" if w is None else str(w) for w in want)
        raise AmassError(f"{path}: key {key!r} has shape {arr.shape}, expected {pretty}")
    arr = arr.astype(np.float64)
    if not np.isfinite(arr).all():
        raise AmassError(f"{path}: key {key!r} has non-finite values")
    if key == "trans":
        worst, limit, what = float(np.abs(arr).max(initial=0.0)), MAX_TRANS_M, "a coordinate of"
    else:  # axis-angle rotations, three numbers per joint
        worst, limit, what = largest_angle(arr), MAX_ANGLE_RAD, "a joint angle of"
    if worst > limit:
        unit = "m" if key == "trans" else "rad"
        raise AmassError(f"{path}: key {key!r} has {what} {worst:.3g} {unit} (at most {limit:g}): "
                         "not a plausible AMASS value")
    return arr


def _scalar(data: np.lib.npyio.NpzFile, keys: tuple[str, ...], path: Path) -> float:
    for key in keys:
        if key in data.files:
            try:
                value = float(np.asarray(_read(data, key, path)).reshape(-1)[0])
            except (ValueError, IndexError, TypeError):
                raise AmassError(f"{path}: key {key!r} is not a number") from None
            if not np.isfinite(value) or not 0 < value <= MAX_FPS:
                raise AmassError(f"{path}: key {key!r} must be a positive frame rate of at most "
                                 f"{MAX_FPS:g}, got {value}")
            return value
    raise AmassError(f"{path}: missing key {keys[0]!r} (the frame rate)")


def load_amass(path: str | Path) -> Motion:
    """Read one AMASS clip; see the module doc for the accepted layouts."""
    path = Path(path)
    try:
        data = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise AmassError(f"{path}: no such file") from None
    except EOFError:  # numpy's answer to a 0-byte file
        raise AmassError(f"{path}: an empty file, not an AMASS .npz archive") from None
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
                meta["gender"] = str(np.asarray(_read(data, "gender", path)).reshape(-1)[0])
            except (ValueError, IndexError):
                raise AmassError(f"{path}: key 'gender' is not a plain string array") from None
    return Motion(root_orient=root, body=body.reshape(frames, 21, 3), trans=trans, fps=fps,
                  hands=None if hands is None else hands.reshape(frames, 30, 3),
                  source=f"amass:{path.name}", meta=meta)
