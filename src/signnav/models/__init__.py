"""The learning stage's models: START (the paper's section IV), its inputs and its checkpoints. Needs torch.

from signnav.models import StartModel, start_config, batch_from_observations, action_loss
model = StartModel(start_config("small"))
logits = model(batch_from_observations(episodes, actions))   # (B, T, 4)
"""

from signnav.models.checkpoint import (
    FORMAT_NAME,
    FORMAT_VERSION,
    average_checkpoints,
    load_checkpoint,
    reconfigure_checkpoint,
    save_checkpoint,
)
from signnav.models.configuration_start import PRESETS, StartConfig, start_config
from signnav.models.inputs import (
    NUM_ACTIONS,
    START_ACTION,
    StartInputs,
    batch_from_observations,
    previous_actions,
)
from signnav.models.modeling_start import StartModel, StartState, action_loss

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "NUM_ACTIONS",
    "PRESETS",
    "START_ACTION",
    "StartConfig",
    "StartInputs",
    "StartModel",
    "StartState",
    "action_loss",
    "batch_from_observations",
    "average_checkpoints",
    "load_checkpoint",
    "previous_actions",
    "reconfigure_checkpoint",
    "save_checkpoint",
    "start_config",
]
