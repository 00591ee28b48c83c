"""Training engine: :func:`fit` (the run), :class:`Trainer` (one optimisation step, checkpoint
save/resume), log sinks, checkpoints and :func:`load_model`, optimiser/schedule, DDP.

``from training.engine import load_model``: ``(model, config)`` from a checkpoint
(``torch.load(weights_only=True)``), model in eval mode (output contract in
:mod:`training.model.hamst3r`).
"""

from training.engine.checkpoint import (
    CheckpointError,
    load_checkpoint,
    load_model,
    save_checkpoint,
)
from training.engine.loop import fit
from training.engine.trainer import NonFiniteLoss, StepResult, Trainer, forward_backward

__all__ = ["CheckpointError", "NonFiniteLoss", "StepResult", "Trainer", "fit", "forward_backward", "load_checkpoint",
           "load_model", "save_checkpoint"]
