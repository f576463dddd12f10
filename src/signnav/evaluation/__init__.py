"""Measurement: the paper's metrics as pure functions (:mod:`.metrics`), and ``signnav eval``: the run folder
and resume, episode records and summaries, the report (:func:`evaluate`)."""

from signnav.evaluation.config import EvalConfig
from signnav.evaluation.evaluate import evaluate

__all__ = ["EvalConfig", "evaluate"]
