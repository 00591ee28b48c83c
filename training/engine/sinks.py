"""Where a training run's numbers and pictures go: sinks with one small interface.

:class:`LogSink` has three methods, each a no-op unless a sink shows that kind of thing:
``scalars(step, group, values)`` (group ``train``: the record of one optimiser step; ``heldout``:
held-out metrics), ``image(step, name, make)`` (``make()`` draws an H x W x 3 uint8 image, called
only by a sink that shows it at that step) and ``close()``. Each sink keeps its own schedule.

- :class:`JsonlSink`: ``log.jsonl``, one JSON object per optimiser step (``train`` records only).
- :class:`TensorBoardSink`: ``tb/``: ``train/*`` every ``log_every`` steps (and step 1),
  ``heldout/*``, image panels every ``image_every`` steps.
- :class:`ProgressSink`: a tqdm bar with the loss and pairs/s.
- :class:`ConsoleSink`: a line every ``log_every`` steps (and step 1), for runs without the bar.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from datagen.atomic import atomic_write_bytes

ImageMaker = Callable[[], np.ndarray]


def _every(step: int, n: int) -> bool:
    return n > 0 and step % n == 0


class LogSink:
    """The interface (module docstring); the defaults ignore everything."""

    def scalars(self, step: int, group: str, values: Mapping[str, Any]) -> None:
        """``values`` of ``group`` at optimiser step ``step`` (numbers; None where not measured)."""

    def image(self, step: int, name: str, make: ImageMaker) -> None:
        """An image ``make()`` would draw (H x W x 3 uint8) at ``step``."""

    def close(self) -> None:
        """Flush and release what the sink holds."""


class Sinks(LogSink):
    """Several sinks as one: each call goes to every sink."""

    def __init__(self, sinks: list[LogSink]) -> None:
        self.sinks = sinks

    def scalars(self, step: int, group: str, values: Mapping[str, Any]) -> None:
        for sink in self.sinks:
            sink.scalars(step, group, values)

    def image(self, step: int, name: str, make: ImageMaker) -> None:
        for sink in self.sinks:
            sink.image(step, name, make)

    def close(self) -> None:
        for sink in self.sinks:
            sink.close()


def truncate_log(path: Path, step: int) -> None:
    """Keep only the log records up to ``step`` (a resumed run rewrites what came after)."""
    if not path.is_file():
        return
    keep = [line for line in path.read_text().splitlines()
            if line.strip() and json.loads(line).get("step", 0) <= step]
    atomic_write_bytes(path, "".join(line + "\n" for line in keep).encode())


class JsonlSink(LogSink):
    """``path`` (``log.jsonl``): ``{"step": N, ...the train record}`` per line, flushed per step.
    A run resumed at ``start_step`` keeps the records up to it; a fresh run (0) starts the file anew."""

    def __init__(self, path: str | Path, start_step: int = 0) -> None:
        path = Path(path)
        if start_step > 0:
            truncate_log(path, start_step)
        elif path.exists():
            path.unlink()
        self.file = open(path, "a")  # noqa: SIM115 -- held for the whole run, closed by close()

    def scalars(self, step: int, group: str, values: Mapping[str, Any]) -> None:
        if group == "train":
            self.file.write(json.dumps({"step": step, **values}) + "\n")
            self.file.flush()

    def close(self) -> None:
        self.file.close()


class TensorBoardSink(LogSink):
    """TensorBoard event files in ``log_dir``; a resumed run (``start_step`` > 0) purges the
    events after its checkpoint's step."""

    def __init__(self, log_dir: str | Path, *, start_step: int = 0, log_every: int = 10,
                 image_every: int = 100) -> None:
        # imported here: tensorboard is slow to import
        from torch.utils.tensorboard import SummaryWriter
        self.writer = SummaryWriter(str(log_dir), purge_step=start_step + 1 if start_step else None)
        self.log_every, self.image_every = log_every, image_every

    def scalars(self, step: int, group: str, values: Mapping[str, Any]) -> None:
        if group == "train" and not (step == 1 or _every(step, max(1, self.log_every))):
            return
        for k, v in values.items():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                self.writer.add_scalar(f"{group}/{k}", v, step)

    def image(self, step: int, name: str, make: ImageMaker) -> None:
        if _every(step, self.image_every):
            self.writer.add_image(name, make(), step, dataformats="HWC")

    def close(self) -> None:
        self.writer.close()


class ProgressSink(LogSink):
    """A tqdm bar up to ``total`` steps (None: open-ended) from ``start_step``."""

    def __init__(self, total: int | None, start_step: int = 0) -> None:
        from tqdm import tqdm
        self.bar = tqdm(total=total, initial=start_step, unit="step", dynamic_ncols=True, mininterval=2.0)

    def scalars(self, step: int, group: str, values: Mapping[str, Any]) -> None:
        if group == "train":
            self.bar.update(1)
            self.bar.set_postfix(loss=f"{values['loss']:.3f}", pairs_s=f"{values['pairs_s']:.2f}", refresh=False)

    def close(self) -> None:
        self.bar.close()


class ConsoleSink(LogSink):
    """``say("step N: loss ... regr ... (s, pairs/s)")`` at step 1 and every ``log_every`` steps."""

    def __init__(self, say: Callable[[str], None], log_every: int = 10) -> None:
        self.say, self.log_every = say, log_every

    def scalars(self, step: int, group: str, values: Mapping[str, Any]) -> None:
        if group == "train" and (step == 1 or _every(step, max(1, self.log_every))):
            self.say(f"step {step}: loss {values['loss']:.4f} regr {values.get('regr', 0):.4f} "
                     f"({values['step_s']:.2f} s, {values['pairs_s']:.2f} pairs/s)")
