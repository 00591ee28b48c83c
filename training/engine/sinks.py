"""Where a training run's numbers and pictures go: sinks with one small interface.

:class:`LogSink` has three methods, each a no-op unless a sink shows that kind of thing:
``scalars(step, group, values)`` (group ``train``: the record of one optimiser step; ``heldout``:
held-out metrics), ``image(step, name, make)`` (``make()`` draws an H x W x 3 uint8 image, called
only by a sink that shows it at that step) and ``close()``. Each sink keeps its own schedule.

- :class:`JsonlSink`: ``log.jsonl``, one JSON object per optimiser step (``train`` records only).
- :class:`TensorBoardSink`: ``tb/``: ``train/*`` every ``log_every`` steps (and step 1),
  ``heldout/*``, image panels every ``image_every`` steps.
- :class:`ProgressSink`: a tqdm bar with the loss and pairs/s; when ``train.minutes`` bounds the
  run, the bar and its estimate follow whichever limit comes first.
- :class:`ConsoleSink`: a line every ``log_every`` steps (and step 1), for runs without the bar.
"""

from __future__ import annotations

import json
import time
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
    keep = [line for line in path.read_text(errors="replace").splitlines() if _step_of(line, step + 1) <= step]
    atomic_write_bytes(path, "".join(line + "\n" for line in keep).encode())


def _step_of(line: str, unreadable: int) -> int:
    """The ``step`` of one log record; ``unreadable`` for a line that is not one (such as the
    half-written last line of a killed run)."""
    try:
        record = json.loads(line)
    except ValueError:
        return unreadable
    step = record.get("step") if isinstance(record, dict) else None
    return step if isinstance(step, int) and not isinstance(step, bool) else unreadable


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


def run_progress(elapsed_s: float, step: int, start_step: int, steps: int | None,
                 minutes: float | None) -> tuple[float, float | None]:
    """``(fraction done, seconds left)`` of a run that stops at ``steps`` (a total) or after
    ``minutes`` of its own wall time, whichever comes first, ``elapsed_s`` into it and at
    ``step`` (it started at ``start_step``). The steps' end is extrapolated from this run's mean
    step time; seconds left is None while nothing bounds the run or no step is done yet to
    extrapolate from, and the fraction is then 0."""
    lefts = []
    if minutes is not None:
        lefts.append(max(0.0, 60.0 * minutes - elapsed_s))
    if steps is not None:
        done = step - start_step
        if step >= steps:
            lefts.append(0.0)
        elif done > 0:
            lefts.append((steps - step) * elapsed_s / done)
    if not lefts:
        return 0.0, None
    left = min(lefts)
    total = elapsed_s + left
    return (elapsed_s / total if total > 0 else 1.0), left


class ProgressSink(LogSink):
    """A tqdm bar from ``start_step`` up to ``total`` steps (None: open-ended). When ``minutes``
    bounds the run too, the bar is the share of the run done and its estimate the time left,
    whichever limit comes first (:func:`run_progress`): a run of 3 minutes with a 100000-step
    budget fills in 3 minutes, not in the 100000 steps' hours. ``clock``: seconds (monotonic),
    the run's start read at construction; ``file``: where the bar goes (tqdm's default: stderr)."""

    def __init__(self, total: int | None, start_step: int = 0, *, minutes: float | None = None,
                 clock: Callable[[], float] | None = None, file: Any = None) -> None:
        from tqdm import tqdm
        self.total, self.start_step, self.minutes = total, start_step, minutes
        self.clock = clock or time.monotonic
        self.start = self.clock()
        self.format_interval = tqdm.format_interval
        if minutes is None:
            self.bar = tqdm(total=total, initial=start_step, unit="step", dynamic_ncols=True, mininterval=2.0,
                            file=file)
        else:  # tqdm's own rate and estimate would be per step: show the share done and the time left
            self.bar = tqdm(total=100.0, unit="%", dynamic_ncols=True, mininterval=2.0, file=file,
                            bar_format="{percentage:3.0f}%|{bar}| {elapsed}{postfix}")

    def scalars(self, step: int, group: str, values: Mapping[str, Any]) -> None:
        if group != "train":
            return
        loss, pairs_s = f"{values['loss']:.3f}", f"{values['pairs_s']:.2f}"
        if self.minutes is None:
            self.bar.update(1)
            self.bar.set_postfix(loss=loss, pairs_s=pairs_s, refresh=False)
            return
        fraction, left = run_progress(self.clock() - self.start, step, self.start_step, self.total, self.minutes)
        of = f"/{self.total}" if self.total is not None else ""
        eta = f"{self.format_interval(left)} left" if left is not None else "time left unknown"
        self.bar.set_postfix_str(f"{eta}, step {step}{of}, loss={loss}, pairs_s={pairs_s}", refresh=False)
        self.bar.update(100.0 * fraction - self.bar.n)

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
