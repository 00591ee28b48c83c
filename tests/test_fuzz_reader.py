"""Fuzzing the shard reader: random byte flips, truncations and member deletions of a small
synthetic shard (two scenes of two 32 x 24 views), a few hundred cases from one seeded generator.
Each case either reads every scene or raises the reader's own :class:`ShardFormatError`: never
another exception, never a hang (a SIGALRM guard per case), and the peak RSS stays bounded.
``validate`` sees a sample of the same cases and always returns a report."""

from __future__ import annotations

import json
import resource
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from synthetic import box_scene, tar_bytes, write_manifest

from datagen.dataset.format import shard_name
from datagen.dataset.shards import ShardFormatError, ShardWriter, iter_samples, iter_tar
from datagen.dataset.validate import validate_dataset

SEED = 20
CASES = 300
VALIDATED_EVERY = 10  # every tenth case also goes through validate
CASE_LIMIT_S = 10  # one case takes milliseconds; this only turns a hang into a failure
RSS_GROWTH_LIMIT_KIB = 200_000  # the shard decodes to ~0.1 MB; a decoded bomb would be far more


class CaseTimeout(Exception):
    pass


def _alarm(signum, frame):
    raise CaseTimeout


def mutate(shard: bytes, members: list[tuple[str, bytes]], rng: np.random.Generator) -> tuple[str, bytes]:
    """One random mutation of ``shard`` (whose members are ``members``): (what was done, bytes)."""
    kind = rng.choice(["flip", "flip", "truncate", "delete", "delete+flip", "flip-member"])
    if kind == "flip":
        data = bytearray(shard)
        at = rng.integers(0, len(data), size=int(rng.integers(1, 9)))
        for i in at:
            data[i] ^= int(rng.integers(1, 256))
        return f"flip bytes {sorted(at.tolist())}", bytes(data)
    if kind == "truncate":
        cut = int(rng.integers(0, len(shard)))
        return f"truncate to {cut} bytes", shard[:cut]
    if kind == "flip-member":  # a flip inside one member's bytes, the tar itself intact
        k = int(rng.integers(0, len(members)))
        name, payload = members[k]
        changed = bytearray(payload)
        at = int(rng.integers(0, len(changed)))
        changed[at] ^= int(rng.integers(1, 256))
        return f"flip {name} byte {at}", tar_bytes(members[:k] + [(name, bytes(changed))] + members[k + 1:])
    k = int(rng.integers(0, len(members)))
    data = tar_bytes(members[:k] + members[k + 1:])
    what = f"delete {members[k][0]}"
    if kind == "delete+flip":
        data = bytearray(data)
        at = int(rng.integers(0, len(data)))
        data[at] ^= int(rng.integers(1, 256))
        what += f", flip byte {at}"
        data = bytes(data)
    return what, data


def read_everything(path: Path) -> int:
    """Read the shard as every reader does: each sample's record, index, views; returns scenes."""
    scenes = 0
    for sample in iter_samples(path):
        _ = sample.index, sample.record, sample.view_records
        sample.decode()
        scenes += 1
    return scenes


@pytest.fixture(scope="module")
def small_shard(tmp_path_factory) -> tuple[bytes, list[tuple[str, bytes]]]:
    root = tmp_path_factory.mktemp("fuzz-source")
    with ShardWriter(root, 0) as writer:
        for index in (0, 1):
            writer.add(box_scene(index, views=2, size=(32, 24)))
    path = root / shard_name(0)
    return path.read_bytes(), list(iter_tar(path))


def test_fuzzed_shards_read_or_raise_the_readers_error(small_shard, tmp_path):
    shard, members = small_shard
    assert read_everything_bytes(shard, tmp_path) == 2  # the unmutated shard reads whole
    rng = np.random.default_rng(SEED)
    root = tmp_path / "ds"
    root.mkdir()
    path = root / shard_name(0)
    write_manifest(root, [{"file": path.name, "scenes": 2, "views": 4, "bytes": len(shard), "sha256": "-"}])
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    outcomes = {"read": 0, "refused": 0}
    wrong: list[str] = []
    previous = signal.signal(signal.SIGALRM, _alarm)
    start = time.monotonic()
    try:
        for case in range(CASES):
            what, data = mutate(shard, members, rng)
            path.write_bytes(data)
            signal.alarm(CASE_LIMIT_S)
            try:
                read_everything(path)
                outcomes["read"] += 1
                if case % VALIDATED_EVERY == 0:
                    validate_dataset(root).text()
            except ShardFormatError:
                outcomes["refused"] += 1
                if case % VALIDATED_EVERY == 0:
                    validate_dataset(root).text()
            except CaseTimeout:
                wrong.append(f"case {case} ({what}): still running after {CASE_LIMIT_S} s")
            except Exception as exc:  # noqa: BLE001 -- the point of the test: name every case that escapes
                wrong.append(f"case {case} ({what}): {type(exc).__name__}: {exc}")
            finally:
                signal.alarm(0)
    finally:
        signal.signal(signal.SIGALRM, previous)
    elapsed = time.monotonic() - start
    assert not wrong, "\n".join(wrong[:20])
    # The mutations reach both outcomes (a test that only ever refuses would prove little).
    assert outcomes["read"] > 10 and outcomes["refused"] > CASES // 3, outcomes
    growth = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss
    assert growth < RSS_GROWTH_LIMIT_KIB, f"peak RSS grew by {growth} KiB over {CASES} cases"
    assert elapsed < 120, f"{CASES} cases took {elapsed:.0f} s"


def read_everything_bytes(data: bytes, folder: Path) -> int:
    path = folder / "whole.tar"
    path.write_bytes(data)
    return read_everything(path)


def test_the_mutations_are_a_pure_function_of_the_seed(small_shard):
    shard, members = small_shard
    first = [mutate(shard, members, rng)[0] for rng in [np.random.default_rng(SEED)] for _ in range(20)]
    again = [mutate(shard, members, rng)[0] for rng in [np.random.default_rng(SEED)] for _ in range(20)]
    assert first == again and len(set(first)) > 10
    json.dumps(first)  # plain strings: a failing case is named in a form one can replay
