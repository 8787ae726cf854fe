"""Learners: the SGIM-SAHT episode loop and its named configurations (docs/algorithms.md §6)."""

from saht.learners import configurations as _configurations  # noqa: F401 (registers learners)
from saht.learners import chime as _chime  # noqa: F401 (registers chime)
from saht.learners import sgim as _sgim  # noqa: F401 (registers the SGIM family)
from saht.learners import unified as _unified  # noqa: F401 (registers saht, the unified learner)
from saht.learners.base import EpisodeLog, Learner, LearnerParams, NoGoals, UniformGoals
from saht.learners.registry import (
    LearnerSpec,
    learner_spec,
    make_learner,
    register_learner,
    registered_learners,
    resolve_params,
)

__all__ = [
    "EpisodeLog",
    "Learner",
    "LearnerParams",
    "LearnerSpec",
    "NoGoals",
    "UniformGoals",
    "learner_spec",
    "make_learner",
    "register_learner",
    "registered_learners",
    "resolve_params",
]
