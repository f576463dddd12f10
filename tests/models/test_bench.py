"""``signnav bench policy``'s pieces on tiny configs: they run the model they name and report times."""

from __future__ import annotations

from tests.models.conftest import TINY

from signnav.models.bench import parameter_counts, step_latency


def test_step_latency_of_a_changed_config():
    for overrides in ({}, {"hint_memory": True}, {"use_prev_action": False}):
        timing = step_latency("small", 1, steps=3, visible=True, overrides={**TINY, **overrides})
        assert 0 < timing["ms"] <= timing["median_ms"]
    mirror = step_latency("small", 1, steps=3, visible=True, overrides=TINY, batch=2)
    assert 0 < mirror["ms"] <= mirror["median_ms"]


def test_parameter_counts_name_the_variants():
    counts = parameter_counts()
    assert counts["small, hint_memory=True"] > counts["small"] > counts["small, use_prev_action=False"]
    assert counts["paper"] > 100 * counts["small, use_spatial=False"]
