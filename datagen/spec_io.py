"""Save a :class:`~datagen.spec.SceneSpec` to disk and load it back exactly, without pickle.

The structure goes to JSON (dataclasses by class name, tuples and dicts kept), every numpy array
to one ``.npz`` loaded with ``allow_pickle=False``. Only the dataclasses of ``datagen.spec`` can
be rebuilt, so a snapshot file can never name code to run. Used to render the very same scene
several times across processes (benchmarks) while scene generation code keeps changing.
"""

from __future__ import annotations

import dataclasses
import io
import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from datagen import spec as spec_module
from datagen.atomic import atomic_write_bytes

_CLASSES = {cls.__name__: cls for cls in vars(spec_module).values()
            if isinstance(cls, type) and dataclasses.is_dataclass(cls)}


class SpecFileError(ValueError):
    """A snapshot that is not a scene spec written by :func:`save_spec`."""


def save_spec(spec: spec_module.SceneSpec, path: str | Path) -> None:
    arrays: dict[str, np.ndarray] = {}

    def encode(value: Any) -> Any:
        if isinstance(value, np.ndarray):
            key = f"a{len(arrays)}"
            arrays[key] = value
            return {"__array__": key}
        if dataclasses.is_dataclass(value):
            return {"__class__": type(value).__name__,
                    "fields": {f.name: encode(getattr(value, f.name))
                               for f in dataclasses.fields(value)}}
        if isinstance(value, tuple):
            return {"__tuple__": [encode(v) for v in value]}
        if isinstance(value, list):
            return [encode(v) for v in value]
        if isinstance(value, dict):
            return {"__dict__": [[encode(k), encode(v)] for k, v in value.items()]}
        if isinstance(value, np.generic):
            return value.item()
        return value

    structure = json.dumps(encode(spec))
    buf = io.BytesIO()
    np.savez(buf, __structure__=np.frombuffer(structure.encode(), dtype=np.uint8), **arrays)
    atomic_write_bytes(Path(path), buf.getvalue())


def load_spec(path: str | Path) -> spec_module.SceneSpec:
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise SpecFileError(f"{path}: not a scene spec snapshot ({exc})") from exc
    if "__structure__" not in arrays:
        raise SpecFileError(f"{path}: no __structure__ entry")

    def decode(value: Any) -> Any:
        if isinstance(value, list):
            return [decode(v) for v in value]
        if not isinstance(value, dict):
            return value
        if "__array__" in value:
            return arrays[value["__array__"]]
        if "__tuple__" in value:
            return tuple(decode(v) for v in value["__tuple__"])
        if "__dict__" in value:
            return {decode(k): decode(v) for k, v in value["__dict__"]}
        name = value.get("__class__")
        if name not in _CLASSES:
            raise SpecFileError(f"{path}: unknown class {name!r}")
        return _CLASSES[name](**{k: decode(v) for k, v in value["fields"].items()})

    try:
        spec = decode(json.loads(arrays["__structure__"].tobytes()))
    except (KeyError, TypeError, json.JSONDecodeError) as exc:
        raise SpecFileError(f"{path}: malformed snapshot ({exc})") from exc
    if not isinstance(spec, spec_module.SceneSpec):
        raise SpecFileError(f"{path}: holds a {type(spec).__name__}, not a SceneSpec")
    return spec
