"""Measurement, ``signnav eval``: the run folder and resume, episode records and summaries, the report
(:func:`evaluate`). The paper's metrics, pure functions, are :mod:`signnav.metrics` (below every stage, so
that training chooses its models by the same SPL)."""

from signnav.evaluation.config import EvalConfig
from signnav.evaluation.evaluate import evaluate

__all__ = ["EvalConfig", "evaluate"]
