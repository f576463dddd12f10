"""The house's rules that a machine can check: the core does not load torch, the registry imports lazily."""

from __future__ import annotations

import subprocess
import sys

import pytest


def _modules_after(statement: str) -> set[str]:
    code = f"import sys; {statement}; print(' '.join(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    return set(out.split())


@pytest.mark.parametrize(
    "statement", ["import signnav.env", "import signnav.runs.rollout", "import signnav.agents"]
)
def test_the_core_does_not_load_torch(statement: str) -> None:
    loaded = _modules_after(statement)
    assert "torch" not in loaded and "torchvision" not in loaded


def test_the_agent_registry_imports_an_agent_only_when_it_is_made() -> None:
    loaded = _modules_after("import signnav.agents")
    assert "signnav.agents.rule" not in loaded and "signnav.agents.oracle" not in loaded
    loaded = _modules_after("from signnav.agents import make_agent; make_agent('rule')")
    assert "signnav.agents.rule" in loaded and "signnav.agents.random" not in loaded


def test_observation_stack_and_unstack_round_trip() -> None:
    import numpy as np

    from signnav.observation import ObservationSpec, stack, unstack

    spec = ObservationSpec(height=8, width=6, hint_size=4)
    first, second = spec.empty(), spec.empty()
    second["rgb"][:] = 7
    second["hint_visible"] = np.int64(1)
    batch = stack([first, second])
    assert batch["rgb"].shape == (2, 8, 6, 3) and batch["hint_visible"].tolist() == [0, 1]
    back = unstack(batch)
    for key in first:
        assert np.array_equal(back[1][key], second[key])
    spec.check(back[0])
    back[0]["depth"] = back[0]["depth"][..., 0]
    with pytest.raises(ValueError, match="depth"):
        spec.check(back[0])
