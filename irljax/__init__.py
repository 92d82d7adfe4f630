"""irljax: incremental RL in dynamic environments (policy relaxation + importance weighting).

Public API::

    from irljax import TrainConfig, make_adapt, make_pretrain, make_method
"""

from irljax.methods import METHODS, MethodParams, make_method, stack_methods
from irljax.train import (
    Loop,
    Metrics,
    TrainConfig,
    init_policy,
    make_adapt,
    make_loop,
    make_pretrain,
)

__all__ = [
    "METHODS",
    "Loop",
    "MethodParams",
    "Metrics",
    "TrainConfig",
    "init_policy",
    "make_adapt",
    "make_loop",
    "make_method",
    "make_pretrain",
    "stack_methods",
]
__version__ = "0.1.0"
