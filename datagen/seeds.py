"""One independent random stream per generation stage, derived from the scene seed and a path of
stage names and indices.

The rule (``docs/architecture.md``): a stage never draws from another stage's generator. Each asks
its :class:`Seeds` node for ``rng(name)`` or a ``child(name, index)`` of its own, so one extra draw
anywhere changes that stage's output and nothing else; adding a stage or a draw to one generator
keeps every other stage of every scene bit-identical. Names are hashed (BLAKE2b), not spawned in
order, so the order in which stages ask for their streams does not matter either.
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass

import numpy as np

# Recorded in dataset.json. Bump when the derivation of streams from (seed, path) changes.
SEED_SCHEME = "stage-streams/1"


def _words(key: str | int) -> list[int]:
    """A path element as four uint32 words: strings and integers never collide."""
    if isinstance(key, bool) or not isinstance(key, (str, int)):
        raise TypeError(f"a seed path element is a str or int, not {type(key).__name__}: {key!r}")
    return list(_tag_words(f"s:{key}" if isinstance(key, str) else f"i:{int(key)}"))


@functools.lru_cache(maxsize=1 << 14)
def _tag_words(tag: str) -> tuple[int, ...]:
    """The four words of a tagged path element: the same few names and indices are hashed for
    every stream a scene asks for, so each is hashed once."""
    digest = hashlib.blake2b(tag.encode(), digest_size=16).digest()
    return tuple(int.from_bytes(digest[k:k + 4], "little") for k in range(0, 16, 4))


@dataclass(frozen=True)
class Seeds:
    """A node of the seed tree: ``Seeds(scene_seed).child("room").rng("layout")``."""

    seed: int
    path: tuple[str | int, ...] = ()

    def child(self, *keys: str | int) -> Seeds:
        """The node below this one at ``keys`` (stage names and indices)."""
        for key in keys:
            _words(key)
        return Seeds(self.seed, self.path + tuple(keys))

    def sequence(self, *keys: str | int) -> np.random.SeedSequence:
        """The seed sequence of the stream at ``keys`` below this node: the seed's low and high
        32-bit words, then each path element's four. They are handed over as one uint32 array:
        numpy turns a list's every int into an array of its own and concatenates them (most of
        a stream's cost, paid for every drawn room piece), and an array of the same words is
        the same entropy, so the same streams."""
        words = list(self._node_words)
        for key in keys:
            words += _words(key)
        return np.random.SeedSequence(np.array(words, dtype=np.uint32))

    @functools.cached_property
    def _node_words(self) -> tuple[int, ...]:
        """The entropy words of this node (seed, then path): a node asked for many streams (a
        room's dressing, one per piece) assembles them once."""
        words = [int(self.seed) & 0xFFFFFFFF, (int(self.seed) >> 32) & 0xFFFFFFFF]
        for key in self.path:
            words += _words(key)
        return tuple(words)

    def rng(self, *keys: str | int) -> np.random.Generator:
        """A fresh generator for the stream at ``keys`` below this node."""
        return np.random.default_rng(self.sequence(*keys))

    def integer(self, *keys: str | int, bits: int = 31) -> int:
        """A non-negative integer seed of ``bits`` bits for a tool that takes one (Cycles: 31)."""
        state = self.sequence(*keys).generate_state(2, np.uint32)
        return int((int(state[0]) << 32) | int(state[1])) & ((1 << bits) - 1)

    def __str__(self) -> str:
        return f"{self.seed}/" + "/".join(str(k) for k in self.path)


__all__ = ["SEED_SCHEME", "Seeds"]
