"""START's memory of the last hint seen (``hint_memory=True``): what it remembers, for how long, and that a
checkpoint given it starts as it was."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch
from tests.models.test_modeling_start import _run_steps

from signnav.errors import SignnavError
from signnav.geometry import Action
from signnav.models import StartModel, load_checkpoint, reconfigure_checkpoint, save_checkpoint

LEFT, RIGHT, FORWARD = int(Action.TURN_LEFT), int(Action.TURN_RIGHT), int(Action.MOVE_FORWARD)


def _remembering(make_model, config) -> StartModel:
    """A model whose memory term is switched on (its factor starts at zero)."""
    model = make_model(config)
    with torch.no_grad():
        model.memory_scale.normal_(0.0, 0.1)
    return model


def _one_hint_at(inputs, step: int):
    """``inputs`` with a hint in view at ``step`` only."""
    visible = torch.zeros_like(inputs.hint_visible)
    visible[:, step] = True
    return replace(inputs, hint_visible=visible, hint_box=inputs.hint_box * visible[..., None])


def test_a_model_given_the_memory_starts_as_it_was(make_model, tiny_config, make_inputs):
    without = make_model(tiny_config())
    memory = make_model(tiny_config(hint_memory=True))
    missing, unexpected = memory.load_state_dict(without.state_dict(), strict=False)
    assert (
        not unexpected
        and missing
        and all(name.split(".")[0].startswith(("memory_", "no_memory")) for name in missing)
    )
    inputs = make_inputs(memory.config, batch=2, length=7)
    with torch.no_grad():
        torch.testing.assert_close(memory(inputs), without(inputs), rtol=0, atol=0)


@pytest.mark.parametrize("use_temporal", [True, False])
def test_incremental_steps_give_the_sequence_logits(make_model, tiny_config, make_inputs, use_temporal):
    config = tiny_config(hint_memory=True, use_temporal=use_temporal)
    model = _remembering(make_model, config)
    inputs = make_inputs(config, batch=3, length=11, lengths=[11, 7, 9], seed=4)
    with torch.no_grad():
        sequence = model(inputs)
        incremental, _ = _run_steps(model, inputs)
    for b, length in enumerate([11, 7, 9]):
        torch.testing.assert_close(incremental[b, :length], sequence[b, :length], rtol=0, atol=1e-4)


def test_a_hint_is_remembered_beyond_the_history(make_model, tiny_config, make_inputs):
    """k = 3: without the memory a hint 6 steps back is forgotten; with it, it changes the action."""
    inputs = _one_hint_at(make_inputs(tiny_config(), batch=2, length=8, seed=5), step=1)
    other = replace(inputs, hint=255 - inputs.hint)  # another arrow on the same sign
    for memory in (False, True):
        config = tiny_config(hint_memory=memory)
        model = _remembering(make_model, config) if memory else make_model(config)
        with torch.no_grad():
            gap = (model(inputs)[:, 7] - model(other)[:, 7]).abs().max()
        assert (gap > 1e-4) == memory


def test_the_memory_counts_turns_and_steps_since_the_hint(make_model, tiny_config, make_inputs):
    """Without the action term, only the actions taken after the last hint matter, and only through how
    far the agent has turned and walked since."""
    config = tiny_config(hint_memory=True, use_prev_action=False)
    model = _remembering(make_model, config)
    inputs = _one_hint_at(make_inputs(config, batch=2, length=9, seed=6), step=3)
    actions = inputs.prev_action.clone()
    actions[:, 1:] = FORWARD

    def logits(prev):
        with torch.no_grad():
            return model(replace(inputs, prev_action=prev))

    base = logits(actions)
    before = actions.clone()
    before[:, 2] = LEFT  # taken before the hint: forgotten at it
    torch.testing.assert_close(logits(before), base, rtol=0, atol=0)
    turned = actions.clone()
    turned[:, 5] = LEFT  # taken after it: the heading since the hint changes from step 5 on
    changed = logits(turned)
    torch.testing.assert_close(changed[:, :5], base[:, :5], rtol=0, atol=0)
    assert (changed[:, 5:] - base[:, 5:]).abs().amax(dim=(0, 2)).min() > 1e-4
    swapped = actions.clone()
    swapped[:, 5], swapped[:, 6] = LEFT, RIGHT
    other_order = actions.clone()
    other_order[:, 5], other_order[:, 6] = RIGHT, LEFT  # the same net turn and steps since the hint
    # from step 8 on the window (k = 3) holds only states after both turns: the same memory, the same logits
    torch.testing.assert_close(logits(swapped)[:, 8], logits(other_order)[:, 8], rtol=0, atol=1e-5)
    assert (logits(swapped)[:, 8] - base[:, 8]).abs().max() > 1e-4  # two forward steps fewer than base


def test_reset_forgets_the_hint(make_model, tiny_config, make_inputs):
    config = tiny_config(hint_memory=True)
    model = _remembering(make_model, config)
    inputs = make_inputs(config, batch=2, length=5, seed=7)
    with torch.no_grad():
        _, state = _run_steps(model, inputs)
        state = state.reset(torch.tensor([True, False]))
        assert not bool(state.seen[0]) and bool(state.seen[1]) and int(state.forward[0]) == 0
        blank = _one_hint_at(inputs, 0)
        blank = replace(blank, hint_visible=torch.zeros_like(blank.hint_visible))
        logits, _ = model.step(state, blank.step(1))
        fresh, _ = model.step(model.new_state(2), blank.step(1))
    torch.testing.assert_close(logits[0], fresh[0], rtol=0, atol=1e-5)


def test_reconfigure_gives_a_checkpoint_the_memory(tmp_path, tiny_config, make_inputs):
    source = StartModel(tiny_config()).eval()
    path = save_checkpoint(tmp_path / "a.safetensors", source)
    with pytest.raises(SignnavError, match="which the checkpoint has not"):
        reconfigure_checkpoint(path, hint_memory=True)
    model, extra = reconfigure_checkpoint(path, new_weights=True, hint_memory=True)
    assert model.config.hint_memory and extra["added"] and extra["seed"] == 0
    assert all(name.startswith(("memory_", "no_memory")) for name in extra["added"])
    again, _ = reconfigure_checkpoint(path, new_weights=True, hint_memory=True)
    assert all(torch.equal(t, again.state_dict()[n]) for n, t in model.state_dict().items())  # seeded
    saved, _ = load_checkpoint(save_checkpoint(tmp_path / "b.safetensors", model, extra))
    inputs = make_inputs(saved.config, 2, 6)
    with torch.no_grad():
        torch.testing.assert_close(saved(inputs), source(inputs), rtol=0, atol=0)
