"""The errors a generation run reports to its caller (``hamgen generate`` prints them, exit 2)."""

from __future__ import annotations


class GenerateError(RuntimeError):
    """Bad arguments for a run, or shards that could not be rendered; the message says which."""


class SceneFailure(GenerateError):
    """One scene that could not be built or rendered; names its index and seed."""

    def __init__(self, index: int, seed: int, error: str) -> None:
        super().__init__(f"scene {index} (scene seed {seed}) failed: {error}")
        self.index, self.seed, self.error = index, seed, error


class RunStoppedError(GenerateError):
    """An error that holds for every scene (no render device, a full disk, ...): the run stopped
    at once, with nothing retried; the message says what to fix."""
