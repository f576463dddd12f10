"""START, the Spatial-Temporal Aware Transformer of the paper's section IV.

    model = StartModel(start_config("small"))
    logits = model(batch)                                  # (B, T, 4), training on whole episodes
    loss = action_loss(logits, actions, weights, batch.mask)

    state = model.new_state(batch_size=1)                  # inference, one frame at a time
    logits, state = model.step(state, batch_from_observations(obs, prev_action))   # (1, 4)

At step i of an episode (all shapes per frame; D is the hidden size):

1. Observation embedding: RGB and depth CNNs of the same architecture (3 and 1 input channels), fused as
   v_o = LayerNorm(v_r + v_d), a grid of C_o channels (one of the two alone for the "rgb"/"depth" modalities).
2. Hint embedding: v_h = LayerNorm(f_h W_h) + LayerNorm(f_b W_p) from the hint CNN's feature f_h and the box
   feature f_b. When no hint is visible, v_h is instead a learnt "no hint" vector (the paper does not say
   what the hint token is then); the hint CNN does not run on those frames.
3. Spatial-aware transformer: a ViT over the grid's patches (linear patch projection, learnt position
   embeddings) whose [CLS] token is v_h. Its patch outputs are f_spa_i; its hint-token output is c_i.
4. State: s_i = LayerNorm(mean(f_spa_i) W_spa) + LayerNorm(c_i W_c) + LayerNorm(onehot(a_{i-1}) W_a), with
   a_{i-1} the action taken before step i (a start token at i = 0). The paper passes the hint token's output
   on to the temporal transformer as its [CLS]; here it is a term of every state, so that the hints of past
   steps stay in the history and the last spatial layer's hint attention (the paper's figure) is trained.
5. Temporal-aware transformer: post-layer-norm (BERT) blocks over the window s_{i-k+1} .. s_i (fewer at an
   episode's start), with learnt position embeddings by the token's age; its last token's output f_s_i goes
   to an MLP action head: 4 logits (0 STOP, 1 MOVE_FORWARD, 2 TURN_LEFT, 3 TURN_RIGHT).

The sequence forward encodes each frame once, then runs the temporal transformer on every step's own window
of k states (cheap vectors). A window, not a banded mask over the whole sequence: with more than one layer a
banded mask lets a step see further back than k - 1 steps through the layers, and then a step of the
incremental path, which keeps only k states, would not give the sequence forward's logits.
Without the spatial-aware transformer (``use_spatial=False``), mean(f_spa_i) is the grid's average and c_i is
v_h; without the temporal one (``use_temporal=False``) there is no action term and the head reads s_i.
With ``use_prev_action=False`` (not in the paper) the states have no action term: the history is views and
hints only (StartConfig says why).

With ``hint_memory=True`` (not in the paper) every state gets one more term, a memory of the last hint seen:

    s_i += gamma * LayerNorm(LayerNorm(v_h_j W_m) + E_turn[turns(j, i)] + E_fwd[forward(j, i)])

where j <= i is the latest step with a hint in view, turns(j, i) the net 15-degree turns taken from step j to
step i (modulo 24) and forward(j, i) the forward steps (at most ``MEMORY_STEPS``); before any hint a learnt
"no memory" vector replaces the sum. gamma, a per-channel factor, starts at zero (LayerScale), so a model
given the memory computes what it did without it until training moves gamma; it is stored divided by
``MEMORY_GAIN`` so that the optimiser moves it as fast as a weight of size one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from signnav.geometry import TURN_ANGLE, Action
from signnav.models.configuration_start import StartConfig
from signnav.models.inputs import NUM_ACTIONS, START_ACTION, StartInputs
from signnav.models.layers import (
    ConvEncoder,
    LightHintEncoder,
    NormedProjection,
    ResNet50HintEncoder,
    SpatialBlock,
    TemporalBlock,
)

MEMORY_STEPS = 63  # forward steps since the last hint that the memory tells apart (15.75 m); more count as 63
MEMORY_GAIN = 16.0  # the memory's factor gamma is stored divided by this (see the module docstring)
HEADINGS = round(2 * math.pi / TURN_ANGLE)  # net turns are counted modulo a full circle (24)


@dataclass(frozen=True)
class StartState:
    """The incremental path's history: the states of the last k - 1 steps of each of B episodes, and (with
    ``hint_memory``) the last hint seen.

    Attributes:
        past: (B, k - 1, D) states, oldest first.
        valid: (B, k - 1) bool: False where the episode has no step that far back.
        memory: (B, D) the hint embedding of the last step with a hint in view, or None without hint_memory.
        seen: (B,) bool: whether the episode has had a hint in view yet.
        turns: (B,) int64: net turns since that step, modulo HEADINGS.
        forward: (B,) int64: forward steps since that step, at most MEMORY_STEPS.
    """

    past: Tensor
    valid: Tensor
    memory: Tensor | None = None
    seen: Tensor | None = None
    turns: Tensor | None = None
    forward: Tensor | None = None

    def reset(self, done: Tensor) -> StartState:
        """The state with the history of the episodes where ``done`` (B,) is True cleared."""
        keep = ~done.to(self.valid.device).view(-1)
        past, valid = self.past * keep[:, None, None], self.valid & keep[:, None]
        if self.memory is None:
            return StartState(past, valid)
        return StartState(
            past, valid, self.memory * keep[:, None], self.seen & keep, self.turns * keep, self.forward * keep
        )


def _frames(inputs: StartInputs, select: Tensor | None = None) -> StartInputs:
    """A (B, T) batch's frames flattened to (N, ...) fields, only those where ``select`` (B T,) if given."""
    fields = (getattr(inputs, name).flatten(0, 1) for name in StartInputs.__dataclass_fields__)
    return StartInputs(*(f if select is None else f[select] for f in fields))


def _unit(image: Tensor, dtype: torch.dtype = torch.float32) -> Tensor:
    """uint8 images -> ``dtype`` in [0, 1]; float images are taken as already in [0, 1]."""
    return (image.float() / 255.0 if image.dtype == torch.uint8 else image.float()).to(dtype)


class StartModel(nn.Module):
    """START (see the module docstring). ``load_hint_weights=False`` skips ``config.hint_weights`` (a
    checkpoint brings its own)."""

    def __init__(self, config: StartConfig, load_hint_weights: bool = True) -> None:
        super().__init__()
        self.config = c = config
        dim, grid_channels = c.hidden_size, c.cnn_channels[-1]
        self.rgb_encoder = ConvEncoder(3, c.cnn_channels) if c.modalities in ("rgbd", "rgb") else None
        self.depth_encoder = ConvEncoder(1, c.cnn_channels) if c.modalities in ("rgbd", "depth") else None
        self.fuse_norm = nn.LayerNorm(grid_channels)
        if c.hint_encoder == "resnet50":
            self.hint_encoder = ResNet50HintEncoder(frozen=c.freeze_hint_encoder)
        else:
            self.hint_encoder = LightHintEncoder(c.hint_channels)
            self.hint_encoder.requires_grad_(not c.freeze_hint_encoder)
        self.hint_proj = NormedProjection(c.hint_features, dim)  # LayerNorm(f_h W_h)
        self.box_proj = NormedProjection(5, dim)  # LayerNorm(f_b W_p)
        self.no_hint = nn.Parameter(torch.zeros(dim))
        if c.use_spatial:
            rows, cols = c.patch_grid
            self.patch_embed = nn.Conv2d(grid_channels, dim, c.patch_cells, stride=c.patch_cells)
            self.spatial_pos = nn.Parameter(torch.zeros(1, 1 + rows * cols, dim))
            self.spatial_blocks = nn.ModuleList(
                SpatialBlock(dim, c.spatial_heads, c.mlp_ratio, c.dropout) for _ in range(c.spatial_depth)
            )
            self.spatial_norm = nn.LayerNorm(dim)
        self.state_spatial = NormedProjection(dim if c.use_spatial else grid_channels, dim)  # W_spa
        self.state_hint = NormedProjection(dim, dim)  # W_c
        if c.use_temporal and c.use_prev_action:
            self.state_action = nn.Sequential(nn.Embedding(NUM_ACTIONS + 1, dim), nn.LayerNorm(dim))  # W_a
        if c.hint_memory:
            self.memory_hint = NormedProjection(dim, dim)  # W_m
            self.memory_turns = nn.Embedding(HEADINGS, dim)
            self.memory_forward = nn.Embedding(MEMORY_STEPS + 1, dim)
            self.no_memory = nn.Parameter(torch.zeros(dim))
            self.memory_norm = nn.LayerNorm(dim)
            self.memory_scale = nn.Parameter(torch.zeros(dim))  # gamma / MEMORY_GAIN, zero: no memory yet
        if c.use_temporal:
            self.temporal_pos = nn.Parameter(torch.zeros(1, c.history_length, dim))
            self.temporal_norm = nn.LayerNorm(dim)
            self.temporal_drop = nn.Dropout(c.dropout)
            self.temporal_blocks = nn.ModuleList(
                TemporalBlock(dim, c.temporal_heads, c.mlp_ratio, c.dropout) for _ in range(c.temporal_depth)
            )
        self.head = nn.Sequential(nn.Linear(dim, dim), nn.GELU(), nn.Linear(dim, NUM_ACTIONS))
        self._init_weights()
        if c.hint_weights is not None and load_hint_weights:
            self.hint_encoder.load_imagenet_weights(c.hint_weights)

    def _init_weights(self) -> None:
        for name, module in self.named_modules():
            if name.startswith("hint_encoder"):  # torchvision's own initialisation, or pretrained weights
                continue
            if isinstance(module, (nn.Linear, nn.Embedding)):
                nn.init.trunc_normal_(module.weight, std=0.02)
            if isinstance(module, nn.Linear) and module.bias is not None:
                nn.init.zeros_(module.bias)
        for name in ("spatial_pos", "temporal_pos", "no_hint", "no_memory"):
            if hasattr(self, name):
                nn.init.trunc_normal_(getattr(self, name), std=0.02)

    @property
    def dtype(self) -> torch.dtype:
        """The weights' dtype (float32; bfloat16 after ``model.to(torch.bfloat16)``, for fast inference);
        inputs are cast to it."""
        return self.head[0].weight.dtype

    def num_parameters(self, trainable_only: bool = False) -> int:
        return sum(p.numel() for p in self.parameters() if p.requires_grad or not trainable_only)

    # ----- one frame -> one state ------------------------------------------------------------------------

    def _observation_grid(self, rgb: Tensor, depth: Tensor) -> Tensor:
        """(N, 3, H, W), (N, 1, H, W) -> v_o (N, C_o, H / cell_px, W / cell_px)."""
        fused, dtype = 0, self.dtype
        if self.rgb_encoder is not None:
            fused = fused + self.rgb_encoder(_unit(rgb, dtype) - 0.5)
        if self.depth_encoder is not None:
            depth = (depth.float() / self.config.max_depth).clamp(0.0, 1.0) - 0.5
            fused = fused + self.depth_encoder(depth.to(dtype))
        return self.fuse_norm(fused.permute(0, 2, 3, 1)).permute(0, 3, 1, 2)  # LayerNorm over channels

    def _hint_embedding(self, hint: Tensor, hint_box: Tensor, visible: Tensor) -> Tensor:
        """(N, 3, c, c), (N, 5), (N,) -> v_h (N, D); the "no hint" vector where not visible."""
        embedding = self.no_hint.expand(len(visible), -1)
        if bool(visible.any()):
            f_h = self.hint_encoder(_unit(hint[visible], self.dtype))  # (n_visible, hint_features)
            v_h = self.hint_proj(f_h) + self.box_proj(hint_box[visible].to(self.dtype))
            embedding = embedding.index_put((visible.nonzero()[:, 0],), v_h.to(embedding.dtype))
        return embedding

    def _spatial(
        self, grid: Tensor, v_h: Tensor, need_weights: bool = False
    ) -> tuple[Tensor, Tensor, Tensor | None]:
        """v_o (N, C_o, h, w), v_h (N, D) -> mean(f_spa) (N, D), hint-token output c (N, D), and the last
        layer's attention weights (N, heads, 1 + P, 1 + P) if asked."""
        patches = self.patch_embed(grid).flatten(2).transpose(1, 2)  # (N, P, D)
        x = torch.cat([v_h[:, None].to(patches.dtype), patches], dim=1) + self.spatial_pos  # (N, 1 + P, D)
        weights = None
        for i, block in enumerate(self.spatial_blocks):
            x, weights = block(x, need_weights=need_weights and i == len(self.spatial_blocks) - 1)
        x = self.spatial_norm(x)
        return x[:, 1:].mean(dim=1), x[:, 0], weights

    def _frame_states(self, frames: StartInputs) -> tuple[Tensor, Tensor]:
        """Frames flattened to (N, ...) in a StartInputs' fields -> states s (N, D) without the memory term,
        and the hint embeddings v_h (N, D)."""
        grid = self._observation_grid(frames.rgb, frames.depth)
        v_h = self._hint_embedding(frames.hint, frames.hint_box, frames.hint_visible.bool())
        if self.config.use_spatial:
            pooled, hint_out, _ = self._spatial(grid, v_h)
        else:
            pooled, hint_out = grid.mean(dim=(2, 3)), v_h
        state = self.state_spatial(pooled) + self.state_hint(hint_out)
        if self.config.use_temporal and self.config.use_prev_action:
            state = state + self.state_action(frames.prev_action)
        return state, v_h

    def _memory_term(self, memory: Tensor, seen: Tensor, turns: Tensor, forward: Tensor) -> Tensor:
        """The memory of the last hint (..., D), whether there is one (...,), the turns and forward steps
        since (...,) -> the term added to the state (..., D)."""
        recalled = self.memory_hint(memory) + self.memory_turns(turns) + self.memory_forward(forward)
        recalled = torch.where(seen[..., None], recalled, self.no_memory.to(recalled.dtype))
        return self.memory_norm(recalled) * (self.memory_scale * MEMORY_GAIN).to(recalled.dtype)

    def _sequence_memory(self, inputs: StartInputs, v_h: Tensor) -> Tensor:
        """The memory term of every step of a (B, T) batch, from its hint embeddings v_h (B, T, D)."""
        batch, length = inputs.shape
        visible = inputs.hint_visible.bool() & inputs.mask.bool()
        steps = torch.arange(length, device=visible.device).expand(batch, length)
        last = torch.where(visible, steps, torch.full_like(steps, -1)).cummax(dim=1).values  # (B, T)
        seen, at = last >= 0, last.clamp_min(0)
        action = inputs.prev_action
        turn = (action == int(Action.TURN_LEFT)).long() - (action == int(Action.TURN_RIGHT)).long()
        heading = turn.cumsum(dim=1)  # counts the actions taken before each step
        moved = (action == int(Action.MOVE_FORWARD)).long().cumsum(dim=1)
        turns = (heading - heading.gather(1, at)) % HEADINGS
        forward = (moved - moved.gather(1, at)).clamp_max(MEMORY_STEPS)
        memory = v_h.gather(1, at[..., None].expand_as(v_h))
        return self._memory_term(memory, seen, turns, forward)

    # ----- the temporal transformer and the head ---------------------------------------------------------

    def _temporal(self, windows: Tensor, key_valid: Tensor) -> Tensor:
        """Windows of states (M, k, D), oldest first, and (M, k) bool -> f_s of each window's last token
        (M, D)."""
        x = self.temporal_drop(self.temporal_norm(windows + self.temporal_pos))
        mask = key_valid[:, None, None, :]  # (M, 1, 1, k): keys only, broadcast over heads and queries
        for block in self.temporal_blocks:
            x = block(x, mask)
        return x[:, -1]

    def forward(self, inputs: StartInputs) -> Tensor:
        """A batch of B sequences of T steps -> action logits (B, T, 4); padded steps' logits are
        meaningless."""
        self._check(inputs)
        batch, length = inputs.shape
        real = inputs.mask.flatten()  # (B T,)
        if bool(real.all()):
            states, v_h = (
                x.view(batch, length, -1) for x in self._frame_states(_frames(inputs))
            )  # (B, T, D)
        else:  # padding is not encoded
            encoded = self._frame_states(_frames(inputs, real))  # (n_real, D) each
            where = (real.nonzero()[:, 0],)
            states, v_h = (
                x.new_zeros(batch * length, x.shape[-1]).index_put(where, x).view(batch, length, -1)
                for x in encoded
            )
        if self.config.hint_memory:
            states = states + self._sequence_memory(inputs, v_h.to(states.dtype))
        if not self.config.use_temporal:
            return self.head(states)
        k = self.config.history_length
        windows = F.pad(states, (0, 0, k - 1, 0)).unfold(1, k, 1).transpose(2, 3)  # (B, T, k, D)
        key_valid = F.pad(inputs.mask, (k - 1, 0)).unfold(1, k, 1).clone()  # (B, T, k)
        key_valid[..., -1] = True  # a padded step sees itself, so that no row of attention is empty
        out = self._temporal(windows.reshape(batch * length, k, -1), key_valid.reshape(batch * length, k))
        return self.head(out).view(batch, length, NUM_ACTIONS)

    # ----- inference, one step at a time -----------------------------------------------------------------

    def new_state(self, batch_size: int = 1) -> StartState:
        """An empty history for ``batch_size`` episodes starting now."""
        k, dim = self.config.history_length, self.config.hidden_size
        device = self.head[0].weight.device
        past = torch.zeros(batch_size, k - 1, dim, device=device, dtype=self.dtype)
        valid = torch.zeros(batch_size, k - 1, dtype=torch.bool, device=device)
        if not self.config.hint_memory:
            return StartState(past, valid)
        count = torch.zeros(batch_size, dtype=torch.long, device=device)
        memory = torch.zeros(batch_size, dim, device=device, dtype=self.dtype)
        return StartState(
            past, valid, memory, torch.zeros_like(count, dtype=torch.bool), count, count.clone()
        )

    def step(self, state: StartState, inputs: StartInputs) -> tuple[Tensor, StartState]:
        """One new frame per episode (a (B, 1) batch) -> logits (B, 4) and the history with it added.

        Encodes the frame once; the logits equal ``forward``'s at this step of the whole sequence."""
        self._check(inputs)
        if inputs.shape[1] != 1:
            raise ValueError(f"step takes one frame per episode, a (B, 1) batch; got (B, T) = {inputs.shape}")
        current, v_h = self._frame_states(_frames(inputs))  # (B, D) each
        memory = state.memory if self.config.hint_memory else None
        if memory is not None:
            if state.seen is None or state.turns is None or state.forward is None:
                raise ValueError("a model with hint_memory steps from a state of its own new_state")
            action, visible = inputs.prev_action[:, 0], inputs.hint_visible[:, 0].bool()
            turn = (action == int(Action.TURN_LEFT)).long() - (action == int(Action.TURN_RIGHT)).long()
            turns = torch.where(visible, 0, (state.turns + turn) % HEADINGS)
            forward = (state.forward + (action == int(Action.MOVE_FORWARD)).long()).clamp_max(MEMORY_STEPS)
            forward = torch.where(visible, 0, forward)
            memory = torch.where(visible[:, None], v_h.to(memory.dtype), memory)
            seen = state.seen | visible
            current = current + self._memory_term(memory.to(current.dtype), seen, turns, forward)
        if not self.config.use_temporal:
            following = (
                state if memory is None else StartState(state.past, state.valid, memory, seen, turns, forward)
            )
            return self.head(current), following
        window = torch.cat([state.past, current[:, None].to(state.past.dtype)], dim=1)  # (B, k, D)
        key_valid = F.pad(state.valid, (0, 1), value=True)  # (B, k)
        logits = self.head(self._temporal(window, key_valid))
        if memory is None:
            return logits, StartState(window[:, 1:], key_valid[:, 1:])
        return logits, StartState(window[:, 1:], key_valid[:, 1:], memory, seen, turns, forward)

    # ----- the attention figure ----------------------------------------------------------------------------

    def hint_attention(self, inputs: StartInputs, average_heads: bool = False) -> Tensor:
        """The last spatial layer's attention of the hint token over the patches: (B, T, heads, P), or
        (B, T, P) averaged over heads; P = rows x columns of ``config.patch_grid``, row-major.

        The weights over the patches sum to 1 minus the hint token's attention to itself."""
        if not self.config.use_spatial:
            raise ValueError("hint_attention needs the spatial-aware transformer (use_spatial=True)")
        self._check(inputs)
        batch, length = inputs.shape
        frames = _frames(inputs)
        grid = self._observation_grid(frames.rgb, frames.depth)
        v_h = self._hint_embedding(frames.hint, frames.hint_box, frames.hint_visible.bool())
        _, _, weights = self._spatial(grid, v_h, need_weights=True)
        attention = weights[:, :, 0, 1:].reshape(batch, length, self.config.spatial_heads, -1)
        return attention.mean(dim=2) if average_heads else attention

    def _check(self, inputs: StartInputs) -> None:
        c = self.config
        expected = {
            "rgb": (3, c.image_height, c.image_width),
            "depth": (1, c.image_height, c.image_width),
            "hint": (3, c.hint_size, c.hint_size),
            "hint_box": (5,),
        }
        for name, shape in expected.items():
            got = tuple(getattr(inputs, name).shape)
            if got[2:] != shape or got[:2] != inputs.shape:
                raise ValueError(
                    f"StartInputs.{name} must be (B, T, {', '.join(map(str, shape))}), got {got}"
                )
        action = inputs.prev_action
        if bool(((action < 0) | (action > START_ACTION)).any()):
            raise ValueError(f"StartInputs.prev_action must be in 0..{START_ACTION}")


def action_loss(
    logits: Tensor,
    actions: Tensor,
    weights: Tensor | None = None,
    mask: Tensor | None = None,
    alternatives: Tensor | None = None,
) -> Tensor:
    """Weighted cross-entropy: sum_t w_t CE(logits_t, a*_t) / sum_t w_t over the real steps of the batch.

    With ``alternatives`` (a second action a'_t counted as right, the expert's second opinion), a step where
    a'_t differs from a*_t costs -log(p(a*_t) + p(a'_t)) instead: either answer is right, and the model is
    not pushed towards the expert's arbitrary pick between two equally good actions.

    Args:
        logits: (B, T, 4), as ``StartModel.forward`` gives them (computed in float32 whatever their dtype).
        actions: (B, T) int64 teacher actions; any value on padded steps.
        weights: (B, T) per-step weights (inflection weighting is the trainer's); None weighs all steps 1.
        mask: (B, T) bool, True on real steps; None takes all as real.
        alternatives: (B, T) int64 second right actions, or None (plain cross-entropy).
    """
    mask = torch.ones_like(actions, dtype=torch.bool) if mask is None else mask.bool()
    weights = torch.ones_like(logits[..., 0], dtype=torch.float32) if weights is None else weights.float()
    targets = actions.masked_fill(~mask, 0)
    ce = F.cross_entropy(logits.float().flatten(0, 1), targets.flatten(), reduction="none").view_as(targets)
    if alternatives is not None:
        others = alternatives.masked_fill(~mask, 0)
        log_p = F.log_softmax(logits.float(), dim=-1)
        either = -torch.logaddexp(
            log_p.gather(-1, targets[..., None])[..., 0], log_p.gather(-1, others[..., None])[..., 0]
        )
        ce = torch.where(others == targets, ce, either)
    weights = torch.where(mask, weights, torch.zeros_like(weights))
    ce = torch.where(mask, ce, torch.zeros_like(ce))
    return (ce * weights).sum() / weights.sum().clamp_min(1e-12)
