from __future__ import annotations

import math

import torch

from signnav.models import StartModel, action_loss


def test_weighted_cross_entropy_by_hand():
    logits = torch.log(torch.tensor([[[0.5, 0.25, 0.125, 0.125], [0.1, 0.7, 0.1, 0.1], [0.25] * 4]]))
    actions = torch.tensor([[0, 1, 99]])  # the padded step's action is garbage
    weights = torch.tensor([[3.0, 1.0, 5.0]])
    mask = torch.tensor([[True, True, False]])
    expected = (3 * -math.log(0.5) + 1 * -math.log(0.7)) / 4
    assert math.isclose(action_loss(logits, actions, weights, mask).item(), expected, rel_tol=1e-6)
    assert math.isclose(
        action_loss(logits[:, :2], actions[:, :2]).item(), (-math.log(0.5) - math.log(0.7)) / 2, rel_tol=1e-6
    )


def test_a_second_right_action_costs_minus_log_of_either_and_pulls_both_up():
    logits = torch.log(torch.tensor([[[0.5, 0.25, 0.125, 0.125], [0.1, 0.6, 0.2, 0.1], [0.25] * 4]]))
    actions = torch.tensor([[0, 2, 1]])
    alternatives = torch.tensor([[0, 1, 3]])  # the same at the first step: plain cross-entropy there
    mask = torch.tensor([[True, True, False]])
    expected = (-math.log(0.5) - math.log(0.2 + 0.6)) / 2
    loss = action_loss(logits, actions, mask=mask, alternatives=alternatives)
    assert math.isclose(loss.item(), expected, rel_tol=1e-6)
    assert loss.item() < action_loss(logits, actions, mask=mask).item()
    assert torch.equal(  # alternatives equal to the actions: the plain loss, to the bit
        action_loss(logits, actions, mask=mask, alternatives=actions), action_loss(logits, actions, mask=mask)
    )
    step = logits[0, 1].clone().requires_grad_(True)
    action_loss(step.view(1, 1, 4), actions[:, 1:2], alternatives=alternatives[:, 1:2]).backward()
    assert step.grad[1] < 0 and step.grad[2] < 0 and step.grad[0] > 0 and step.grad[3] > 0


def test_every_trainable_parameter_gets_a_gradient(tiny_config, make_inputs):
    config = tiny_config()
    model = StartModel(config)
    inputs = make_inputs(config, batch=2, length=5, lengths=[5, 3])
    action_loss(model(inputs), torch.randint(0, 4, (2, 5)), mask=inputs.mask).backward()
    missing = [n for n, p in model.named_parameters() if p.grad is None or not bool(p.grad.abs().sum() > 0)]
    assert missing == []


def test_a_tiny_model_overfits_a_fixed_batch(tiny_config, make_inputs):
    torch.manual_seed(0)
    config = tiny_config()
    model = StartModel(config)
    inputs = make_inputs(config, batch=4, length=6, lengths=[6, 6, 5, 3], seed=4)
    actions = torch.randint(0, 4, (4, 6), generator=torch.Generator().manual_seed(5))
    weights = 1.0 + (actions != torch.roll(actions, 1, dims=1)).float()  # inflection-like weights
    optimiser = torch.optim.AdamW(model.parameters(), lr=3e-3)
    losses = []
    for _ in range(80):
        loss = action_loss(model(inputs), actions, weights, inputs.mask)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        losses.append(loss.item())
    assert losses[0] > 1.2 and losses[-1] < 0.2 * losses[0], losses[::10]
    model.eval()
    with torch.no_grad():
        predicted = model(inputs).argmax(-1)
    assert bool((predicted[inputs.mask] == actions[inputs.mask]).all())
