"""Scene spec snapshots round-trip exactly and refuse anything else."""

import numpy as np
import pytest

from datagen.recipe import recipe_from_dict
from datagen.scene import build_scene
from datagen.spec_io import SpecFileError, load_spec, save_spec


def _assert_same(a, b):
    import dataclasses

    assert type(a) is type(b)
    if dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            _assert_same(getattr(a, f.name), getattr(b, f.name))
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _assert_same(x, y)
    elif isinstance(a, dict):
        assert list(a) == list(b)
        for k in a:
            _assert_same(a[k], b[k])
    else:
        assert a == b


def test_a_built_scene_round_trips_exactly(tmp_path):
    spec = build_scene(recipe_from_dict({"seed": 3, "persons": {"count": [2, 2]}}), 1)
    save_spec(spec, tmp_path / "scene.npz")
    back = load_spec(tmp_path / "scene.npz")
    _assert_same(spec, back)
    assert back.to_json() == spec.to_json()


def test_other_files_are_refused(tmp_path):
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(SpecFileError, match="not a scene spec snapshot"):
        load_spec(tmp_path / "junk.npz")
    np.savez(tmp_path / "arrays.npz", x=np.zeros(3))
    with pytest.raises(SpecFileError, match="no __structure__"):
        load_spec(tmp_path / "arrays.npz")
    evil = b'{"__class__": "Popen", "fields": {"args": ["true"]}}'
    np.savez(tmp_path / "evil.npz", __structure__=np.frombuffer(evil, dtype=np.uint8))
    with pytest.raises(SpecFileError, match="unknown class 'Popen'"):
        load_spec(tmp_path / "evil.npz")
