"""Two-view pointmap network (DUSt3R/MASt3R style); see :mod:`training.model.net`."""

from training.model.net import CONFIGS, ModelConfig, PairNet, build_model, count_parameters, get_config

__all__ = ["CONFIGS", "ModelConfig", "PairNet", "build_model", "count_parameters", "get_config"]
