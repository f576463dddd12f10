"""The tiny START checkpoint of the agent's tests, shared by the benchmark scripts' tests."""

import importlib.util

if importlib.util.find_spec("torch") is not None:  # the learning stage's extra
    from tests.agents.test_start import checkpoint  # noqa: F401
