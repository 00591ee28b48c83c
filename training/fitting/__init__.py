"""Anny body fitting to fused, DensePose-labelled 3D points; see :mod:`training.fitting.anny_fit`."""

from training.fitting.anny_fit import BONE_LIMITS_DEG, AnnyFitter, FitResult

__all__ = ["BONE_LIMITS_DEG", "AnnyFitter", "FitResult"]
