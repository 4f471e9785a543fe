"""IBTS trajectory predictor (paper §3, stage 2): which pool team does the recent history look like?

Input h_t: the last `window` (20) completed steps t-20 .. t-1; per step and seat, in absolute seat
order, x, y, facing, held item (before the step) and the executed action (`overcooked.features.
predictor_features`). One token per step: the seats' embedded features concatenated and projected to
d_model; steps before t = 0 are padding tokens, masked. A learned summary token is prepended and its
encoder output is the pooled embedding c_t (64-d), so an all-padding window (t = 0) still gives one.
Head: softmax over the M pool teams.

`OnlinePredictor` is the one stateful wrapper used by training, evaluation and the server: it takes
one step of B games at a time, keeps the rolling window, and returns (c_t, p_t).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file
from torch import nn
from torch.nn import functional as F

WINDOW = 20
N_FEATURES = 5  # x, y, facing, held, action


@dataclass(frozen=True)
class PredictorShape:
    """Everything needed to rebuild a predictor (stored beside its weights)."""

    n_agents: int
    n_teams: int
    grid_size: int
    """max(W, H) of the layout: the x and y embedding tables' size."""
    window: int = WINDOW
    d_model: int = 64
    heads: int = 4
    layers: int = 2
    feedforward: int = 128
    dropout: float = 0.1

    def to_dict(self) -> dict[str, int | float]:
        return asdict(self)


class TrajectoryPredictor(nn.Module):
    """Transformer encoder over step tokens -> (c_t, team logits)."""

    def __init__(self, shape: PredictorShape) -> None:
        super().__init__()
        self.shape = shape
        e = 8  # embedding width per feature
        self.x = nn.Embedding(shape.grid_size, e)
        self.y = nn.Embedding(shape.grid_size, e)
        self.facing = nn.Embedding(4, e)
        self.held = nn.Embedding(4, e)
        self.action = nn.Embedding(6, e)
        self.project = nn.Linear(shape.n_agents * 5 * e, shape.d_model)
        self.summary = nn.Parameter(torch.zeros(1, 1, shape.d_model))
        self.position = nn.Parameter(torch.zeros(1, shape.window + 1, shape.d_model))
        nn.init.normal_(self.position, std=0.02)
        layer = nn.TransformerEncoderLayer(shape.d_model, shape.heads, shape.feedforward, shape.dropout,
                                           batch_first=True)
        self.encoder = nn.TransformerEncoder(layer, shape.layers, enable_nested_tensor=False)
        self.head = nn.Linear(shape.d_model, shape.n_teams)

    def forward(self, features: torch.Tensor, valid: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Embed windows.

        Args:
            features: (N, window, A, 5) int64 per-step features, oldest first.
            valid: (N, window) bool, False for padding steps.

        Returns:
            c: (N, d_model) pooled embedding; logits: (N, M).
        """
        return self.encode(self.tokens(features), valid)

    def tokens(self, features: torch.Tensor) -> torch.Tensor:
        """Step tokens (..., d_model) of per-step features (..., A, 5); each step's token depends on that step only."""
        tables = (self.x, self.y, self.facing, self.held, self.action)  # F.embedding: no module call per table
        joined = torch.cat([F.embedding(features[..., i], table.weight) for i, table in enumerate(tables)], dim=-1)
        return F.linear(joined.reshape(*joined.shape[:-2], -1), self.project.weight, self.project.bias)

    def encode(self, tokens: torch.Tensor, valid: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(c, logits) of windows of step tokens (N, window, d_model)."""
        n = tokens.shape[0]
        tokens = torch.cat([self.summary.expand(n, -1, -1), tokens], dim=1) + self.position
        # Full windows (all but the first 20 steps of an episode) need no mask: the unmasked softmax is
        # several times faster on CPU than the masked one, and the result is the same.
        padding = None if bool(valid.all()) else \
            torch.cat([torch.zeros(n, 1, dtype=torch.bool, device=valid.device), ~valid], dim=1)
        if self.training:
            c = self.encoder(tokens, src_key_padding_mask=padding)[:, 0]
            return c, self.head(c)
        # the same function; the last layer computes only the summary token's output. Iterating the ModuleList
        # (not slicing it: a slice builds a new module) and calling F.linear keep Python's share small at batch 1
        *inner, last = self.encoder.layers
        for layer in inner:
            tokens = _layer_output(layer, tokens, padding)
        c = _summary_output(last, tokens, padding)
        return c, F.linear(c, self.head.weight, self.head.bias)


def _layer_output(layer: nn.TransformerEncoderLayer, x: torch.Tensor, padding: torch.Tensor | None) -> torch.Tensor:
    """`layer(x, src_key_padding_mask=padding)`, by the fused kernel the layer itself picks for inference.

    Without gradients the layer runs `torch._transformer_encoder_layer_fwd`, after a dozen checks in Python
    (hooks on every submodule among them) that cost a server's one-game step more than the kernel. They hold
    for this model's layers by construction (batch first, ReLU, an even head count, no hooks), so the kernel is
    called directly; elsewhere the layer decides (a test checks both give the same numbers, torch is pinned).
    """
    attention = layer.self_attn
    if torch.is_grad_enabled() or layer.training or attention.num_heads % 2 or \
            not torch.backends.mha.get_fastpath_enabled():
        return layer(x, src_key_padding_mask=padding)
    mask, kind = attention.merge_masks(None, padding, x)
    return torch._transformer_encoder_layer_fwd(
        x, attention.embed_dim, attention.num_heads, attention.in_proj_weight, attention.in_proj_bias,
        attention.out_proj.weight, attention.out_proj.bias, layer.activation_relu_or_gelu == 2, layer.norm_first,
        layer.norm1.eps, layer.norm1.weight, layer.norm1.bias, layer.norm2.weight, layer.norm2.bias,
        layer.linear1.weight, layer.linear1.bias, layer.linear2.weight, layer.linear2.bias, mask, kind)


def _summary_output(layer: nn.TransformerEncoderLayer, x: torch.Tensor, padding: torch.Tensor | None) -> torch.Tensor:
    """Output of a (post-norm) encoder layer at position 0 only: attention with the one query, then feed-forward.

    The attention is `layer.self_attn`'s computation written out (the same projections, heads and kernel, so
    the same numbers): nn.MultiheadAttention's Python checks cost more than its arithmetic at a server's
    batch of one game.
    """
    attention = layer.self_attn
    n, t, d = x.shape
    h = attention.num_heads
    weight, bias = attention.in_proj_weight, attention.in_proj_bias
    query = x[:, :1]
    # as F.multi_head_attention_forward lays it out (sequence first), so that the kernels add up alike
    q = F.linear(query.transpose(0, 1), weight[:d], bias[:d]).view(1, n, h, d // h).permute(1, 2, 0, 3)
    kv = F.linear(x.transpose(0, 1), weight[d:], bias[d:]).unflatten(-1, (2, d)).unsqueeze(0).transpose(0, -2)
    k, v = (part.view(t, n, h, d // h).permute(1, 2, 0, 3) for part in kv.squeeze(-2).contiguous())
    mask = None if padding is None else \
        torch.zeros(n, 1, 1, t, dtype=x.dtype, device=x.device).masked_fill(padding[:, None, None], float("-inf"))
    attended = F.scaled_dot_product_attention(q, k, v, attn_mask=mask).permute(2, 0, 1, 3).reshape(n, d)
    attended = F.linear(attended, attention.out_proj.weight, attention.out_proj.bias)[:, None]
    # inference only (the caller's eval mode): dropout is the identity, and the norms and linears are called as
    # their modules' forward calls them
    norm1, norm2 = layer.norm1, layer.norm2
    y = F.layer_norm(query + attended, norm1.normalized_shape, norm1.weight, norm1.bias, norm1.eps)
    hidden = layer.activation(F.linear(y, layer.linear1.weight, layer.linear1.bias))
    y = F.layer_norm(y + F.linear(hidden, layer.linear2.weight, layer.linear2.bias), norm2.normalized_shape,
                     norm2.weight, norm2.bias, norm2.eps)
    return y[:, 0]


class TokenTable:
    """A frozen predictor's step tokens as one lookup: `model.tokens` of (B, A, 5) features, for a server's steps.

    `project` is linear, so a step's token is its bias plus, for every seat and feature, that feature value's
    embedding through its block of `project`: one `embedding_bag` over a table of those rows instead of five
    lookups, a concatenation and a matmul. The same numbers up to summation order (about 1e-7); training keeps
    `model.tokens`.
    """

    def __init__(self, model: TrajectoryPredictor) -> None:
        tables = [model.x.weight, model.y.weight, model.facing.weight, model.held.weight, model.action.weight]
        e, seats = tables[0].shape[1], model.shape.n_agents
        with torch.no_grad():
            blocks = model.project.weight.T.reshape(seats, len(tables), e, -1)  # (A, 5, e, d)
            rows = [table @ blocks[seat, i] for seat in range(seats) for i, table in enumerate(tables)]
            self.table = torch.cat(rows)
            self.bias = model.project.bias.detach().clone()
        self.offsets = torch.tensor([0] + [len(r) for r in rows[:-1]]).cumsum(0)  # each (seat, feature)'s first row

    def __call__(self, features: torch.Tensor) -> torch.Tensor:
        return F.embedding_bag(features.flatten(1) + self.offsets, self.table, mode="sum") + self.bias


class OnlinePredictor:
    """A rolling window over B games, stepped once per environment step (training, evaluation, server).

    Examples:
        >>> shape = PredictorShape(n_agents=2, n_teams=3, grid_size=5)
        >>> online = OnlinePredictor(TrajectoryPredictor(shape).eval(), games=4)
        >>> c, p = online.current()
        >>> c.shape, p.shape
        (torch.Size([4, 64]), torch.Size([4, 3]))
    """

    def __init__(self, model: TrajectoryPredictor, games: int) -> None:
        self.model = model
        shape = model.shape
        self.features = torch.zeros(games, shape.window, shape.n_agents, N_FEATURES, dtype=torch.long)
        self.valid = torch.zeros(games, shape.window, dtype=torch.bool)
        self.sync()

    @torch.no_grad()
    def sync(self) -> None:
        """Recompute the cached step tokens from `features` (after `features` was set directly)."""
        self.tokens = self.model.tokens(self.features)

    def reset(self, games: np.ndarray | None = None) -> None:
        """Empty the window of some games (all when None), e.g. at an episode start."""
        index = slice(None) if games is None else torch.as_tensor(games)
        self.features[index] = 0
        self.valid[index] = False

    @torch.no_grad()
    def push(self, step_features: np.ndarray, tokens: torch.Tensor | None = None) -> None:
        """Append one completed step: (B, A, 5) from `overcooked.features.predictor_features`.

        `tokens` (B, d_model) are `model.tokens` of those features when the caller computed them already
        (batched over many games' predictors, as `agents.ibts.IBTSAgent.act_batch` does).
        """
        new = torch.as_tensor(step_features, dtype=torch.long)
        self.features = torch.cat([self.features[:, 1:], new[:, None]], dim=1)
        self.valid = torch.cat([self.valid[:, 1:], torch.ones_like(self.valid[:, :1])], dim=1)
        token = self.model.tokens(new) if tokens is None else tokens
        self.tokens = torch.cat([self.tokens[:, 1:], token[:, None]], dim=1)

    @torch.no_grad()
    def current(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(c_t (B, d_model), p_t (B, M)) for the window as it stands."""
        c, logits = self.model.encode(self.tokens, self.valid)
        return c, torch.softmax(logits, dim=-1)


def windows(features: np.ndarray, window: int = WINDOW) -> tuple[np.ndarray, np.ndarray]:
    """All windows h_t of one episode, the same rule as `OnlinePredictor`.

    Args:
        features: (T, A, 5) per-step features of an episode.
        window: steps per window.

    Returns:
        (T, window, A, 5) features and (T, window) validity: window t holds steps t-window .. t-1.
    """
    t_len = features.shape[0]
    padded = np.concatenate([np.zeros((window,) + features.shape[1:], dtype=features.dtype), features])
    index = np.arange(t_len)[:, None] + np.arange(window)[None, :]  # (T, window) rows of `padded`
    valid = index >= window
    return padded[index], valid


PREDICTOR_FILE = "predictor.safetensors"
PREDICTOR_META = "predictor.json"


class PredictorError(ValueError):
    """A predictor directory that cannot be used; the message names the directory and the problem."""


def load_predictor(directory: Path) -> tuple[TrajectoryPredictor, list[float], dict[str, Any]]:
    """(model in eval mode, quality scores S(m), meta) of a directory that `training.algorithms.predictor` wrote.

    Raises:
        PredictorError: a missing or unreadable file, or weights that do not fit the stored shape.
    """
    try:
        meta = json.loads((directory / PREDICTOR_META).read_text())
        shape = PredictorShape(**meta["shape"])
        quality = [float(s) for s in meta["quality"]]
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as error:
        raise PredictorError(f"{directory}: unreadable {PREDICTOR_META}: {error!r}") from error
    if len(quality) != shape.n_teams:
        raise PredictorError(f"{directory}: {len(quality)} quality scores for {shape.n_teams} teams")
    model = TrajectoryPredictor(shape)
    try:
        model.load_state_dict(load_file(str(directory / PREDICTOR_FILE)))
    except (SafetensorError, OSError, RuntimeError) as error:
        raise PredictorError(f"{directory}: cannot load {PREDICTOR_FILE}: {error}") from error
    return model.eval(), quality, meta
