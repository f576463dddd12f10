from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from signnav.models import StartModel, start_config


def _names(model: StartModel) -> set[str]:
    return {name.split(".")[0] for name, _ in model.named_parameters()}


def _run_steps(model: StartModel, inputs, state=None):
    state = model.new_state(inputs.shape[0]) if state is None else state
    logits = []
    for t in range(inputs.shape[1]):
        step_logits, state = model.step(state, inputs.step(t))
        logits.append(step_logits)
    return torch.stack(logits, dim=1), state


def test_shapes(make_model, tiny_config, make_inputs):
    config = tiny_config()
    model = make_model(config)
    inputs = make_inputs(config, batch=3, length=5)
    assert model(inputs).shape == (3, 5, 4)
    logits, state = model.step(model.new_state(3), inputs.step(0))
    assert logits.shape == (3, 4) and state.past.shape == (3, 2, 32) and state.valid.shape == (3, 2)
    attention = model.hint_attention(inputs)
    assert attention.shape == (3, 5, 2, 16)  # (B, T, heads, 4 x 4 patches)
    total = attention.sum(dim=-1)  # the rest is the hint token's attention to itself
    assert bool(((total > 0) & (total < 1)).all())
    assert model.hint_attention(inputs, average_heads=True).shape == (3, 5, 16)


def test_later_frames_do_not_change_earlier_logits(make_model, tiny_config, make_inputs):
    config = tiny_config()
    model = make_model(config)
    inputs = make_inputs(config, batch=2, length=6)
    changed = replace(inputs, rgb=inputs.rgb.clone(), prev_action=inputs.prev_action.clone())
    changed.rgb[:, 3] = 255 - changed.rgb[:, 3]
    changed.prev_action[:, 3] = (changed.prev_action[:, 3] + 1) % 4
    with torch.no_grad():
        before, after = model(inputs), model(changed)
    torch.testing.assert_close(before[:, :3], after[:, :3], rtol=0, atol=0)
    assert (before[:, 3] - after[:, 3]).abs().max() > 1e-4


def test_a_frame_more_than_k_steps_back_does_not_change_the_logits(make_model, tiny_config, make_inputs):
    config = tiny_config(history_length=3, temporal_depth=3)  # depth > 1: a banded mask would leak
    model = make_model(config)
    inputs = make_inputs(config, batch=2, length=7)
    changed = replace(inputs, rgb=inputs.rgb.clone(), depth=inputs.depth.clone())
    changed.rgb[:, 1] = 255 - changed.rgb[:, 1]
    changed.depth[:, 1] = config.max_depth - changed.depth[:, 1]
    with torch.no_grad():
        before, after = model(inputs), model(changed)
    assert (before[:, 1:4] - after[:, 1:4]).abs().amax(dim=(0, 2)).min() > 1e-4  # steps 1..3 see frame 1
    torch.testing.assert_close(before[:, 4:], after[:, 4:], rtol=0, atol=0)  # steps 4.. do not


def test_incremental_steps_give_the_sequence_logits(make_model, tiny_config, make_inputs):
    config = tiny_config(history_length=4)
    model = make_model(config)
    inputs = make_inputs(config, batch=2, length=9, seed=1)
    with torch.no_grad():
        sequence = model(inputs)
        incremental, _ = _run_steps(model, inputs)
    torch.testing.assert_close(incremental, sequence, rtol=0, atol=1e-4)


def test_padding_does_not_change_a_shorter_episode(make_model, tiny_config, make_inputs):
    config = tiny_config()
    model = make_model(config)
    inputs = make_inputs(config, batch=2, length=6, lengths=[6, 4], seed=2)
    alone = make_inputs(config, batch=2, length=4, seed=2)
    alone = replace(alone, **{k: getattr(inputs, k)[1:, :4] for k in ("rgb", "depth", "hint", "hint_box")})
    alone = replace(alone, hint_visible=inputs.hint_visible[1:, :4], prev_action=inputs.prev_action[1:, :4])
    alone = replace(alone, mask=inputs.mask[1:, :4])
    with torch.no_grad():
        padded, single = model(inputs), model(alone)
    assert bool(torch.isfinite(padded).all())
    torch.testing.assert_close(padded[1:, :4], single, rtol=0, atol=1e-5)


def test_reset_starts_one_episode_over(make_model, tiny_config, make_inputs):
    config = tiny_config()
    model = make_model(config)
    inputs = make_inputs(config, batch=2, length=5, seed=3)
    with torch.no_grad():
        _, state = _run_steps(model, inputs)  # both episodes have a history now
        state = state.reset(torch.tensor([True, False]))
        logits, _ = model.step(state, inputs.step(0))
        fresh, _ = model.step(model.new_state(2), inputs.step(0))
    torch.testing.assert_close(logits[0], fresh[0], rtol=0, atol=1e-5)
    assert (logits[1] - fresh[1]).abs().max() > 1e-4


def test_hint_crop_is_ignored_where_no_hint_is_visible(make_model, tiny_config, make_inputs):
    config = tiny_config()
    model = make_model(config)
    inputs = make_inputs(config, batch=2, length=4)
    inputs = replace(inputs, hint_visible=torch.zeros_like(inputs.hint_visible), hint_box=inputs.hint_box * 0)
    other = replace(inputs, hint=255 - inputs.hint)
    with torch.no_grad():
        torch.testing.assert_close(model(inputs), model(other), rtol=0, atol=0)
        seen = replace(other, hint_visible=torch.ones_like(other.hint_visible))
        assert (model(seen) - model(other)).abs().max() > 1e-4


def test_ablations_change_the_parameters(make_model, tiny_config, make_inputs):
    full = _names(StartModel(tiny_config()))
    assert {"patch_embed", "spatial_blocks", "temporal_blocks", "state_action"} <= full
    for overrides, gone in [
        ({"use_spatial": False}, {"patch_embed", "spatial_pos", "spatial_blocks", "spatial_norm"}),
        ({"use_temporal": False}, {"temporal_blocks", "temporal_pos", "temporal_norm", "state_action"}),
        ({"use_prev_action": False}, {"state_action"}),
    ]:
        config = tiny_config(**overrides)
        model = make_model(config)
        assert _names(model) == full - gone
        assert model(make_inputs(config, batch=2, length=3)).shape == (2, 3, 4)


def test_without_temporal_transformer_the_action_is_from_the_current_frame(
    make_model, tiny_config, make_inputs
):
    config = tiny_config(use_temporal=False)
    model = make_model(config)
    inputs = make_inputs(config, batch=2, length=4)
    changed = replace(inputs, rgb=255 - inputs.rgb, prev_action=inputs.prev_action.clone())
    changed.rgb[:, 3] = inputs.rgb[:, 3]
    changed.prev_action[:, 3] = (changed.prev_action[:, 3] + 1) % 4  # no action term either
    with torch.no_grad():
        torch.testing.assert_close(model(inputs)[:, 3], model(changed)[:, 3], rtol=0, atol=1e-6)
        incremental, _ = _run_steps(model, inputs)
        torch.testing.assert_close(incremental, model(inputs), rtol=0, atol=1e-5)


def test_without_the_previous_action_only_the_views_and_hints_matter(make_model, tiny_config, make_inputs):
    config = tiny_config(use_prev_action=False)
    model = make_model(config)
    inputs = make_inputs(config, batch=2, length=6, seed=4)
    other = replace(inputs, prev_action=(inputs.prev_action + 1) % 4)  # any other actions taken
    seen = replace(inputs, rgb=inputs.rgb.clone())
    seen.rgb[:, 2] = 255 - seen.rgb[:, 2]  # an earlier view still counts
    with torch.no_grad():
        torch.testing.assert_close(model(inputs), model(other), rtol=0, atol=0)
        assert (model(seen)[:, 3:] - model(inputs)[:, 3:]).abs().max() > 1e-4
        incremental, _ = _run_steps(model, inputs)
    torch.testing.assert_close(incremental, model(inputs), rtol=0, atol=1e-4)


def test_without_spatial_transformer_no_attention_readout(tiny_config, make_inputs):
    config = tiny_config(use_spatial=False)
    with pytest.raises(ValueError, match="use_spatial"):
        StartModel(config).hint_attention(make_inputs(config, batch=1, length=1))


@pytest.mark.parametrize(
    ("modalities", "gone", "ignored"), [("rgb", "depth_encoder", "depth"), ("depth", "rgb_encoder", "rgb")]
)
def test_modalities(make_model, tiny_config, make_inputs, modalities, gone, ignored):
    config = tiny_config(modalities=modalities)
    model = make_model(config)
    assert _names(model) == _names(StartModel(tiny_config())) - {gone}
    inputs = make_inputs(config, batch=2, length=3)
    other = replace(inputs, **{ignored: getattr(make_inputs(config, batch=2, length=3, seed=9), ignored)})
    with torch.no_grad():
        torch.testing.assert_close(model(inputs), model(other), rtol=0, atol=0)


def test_bfloat16_autocast_on_cpu(tiny_config, make_inputs):
    config = tiny_config()
    model = StartModel(config)
    inputs = make_inputs(config, batch=2, length=4)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        logits = model(inputs)
        step_logits, _ = model.step(model.new_state(2), inputs.step(0))
    assert (
        logits.shape == (2, 4, 4)
        and bool(torch.isfinite(logits).all())
        and bool(torch.isfinite(step_logits).all())
    )
    logits.float().sum().backward()
    assert model.head[0].weight.grad is not None


def test_inputs_of_the_wrong_size_are_refused(tiny_config, make_inputs):
    model = StartModel(tiny_config())
    inputs = make_inputs(tiny_config(image_height=64, image_width=64), batch=1, length=2)
    with pytest.raises(ValueError, match=r"StartInputs.rgb must be \(B, T, 3, 32, 32\)"):
        model(inputs)
    with pytest.raises(ValueError, match="one frame"):
        model.step(model.new_state(1), make_inputs(tiny_config(), batch=1, length=2))


def test_frozen_light_hint_encoder(tiny_config):
    model = StartModel(tiny_config(freeze_hint_encoder=True))
    assert not any(p.requires_grad for p in model.hint_encoder.parameters())
    assert model.num_parameters(trainable_only=True) < model.num_parameters()


def test_preset_parameter_counts():
    small = StartModel(start_config("small"))
    assert 1_000_000 <= small.num_parameters() <= 3_000_000
    paper = StartModel(start_config("paper", freeze_hint_encoder=True)).train()
    assert paper.hint_encoder.net.fc.__class__.__name__ == "Identity"
    assert not paper.hint_encoder.net.training  # frozen batch norms stay in eval mode
    assert paper.spatial_pos.shape == (1, 50, 768)  # hint token + 7 x 7 patches
    assert 100_000_000 <= paper.num_parameters() <= 130_000_000
