"""The HAMSt3R-style two-view network (:mod:`training.model.hamst3r`; output contract there)."""

from training.model.hamst3r import (
    CONFIGS,
    HAMSt3R,
    ModelConfig,
    build_model,
    count_parameters,
    get_config,
)

__all__ = ["CONFIGS", "HAMSt3R", "ModelConfig", "build_model", "count_parameters", "get_config"]
