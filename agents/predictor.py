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
        parts = [self.x(features[..., 0]), self.y(features[..., 1]), self.facing(features[..., 2]),
                 self.held(features[..., 3]), self.action(features[..., 4])]
        joined = torch.cat(parts, dim=-1)
        return self.project(joined.reshape(*joined.shape[:-2], -1))

    def encode(self, tokens: torch.Tensor, valid: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(c, logits) of windows of step tokens (N, window, d_model).

        In eval mode the fast path computes it (`encode_projected`): the same function, to float rounding.
        """
        if not self.training:
            return self.encode_projected(tokens, self.project_tokens(tokens), valid)
        n = tokens.shape[0]
        tokens = torch.cat([self.summary.expand(n, -1, -1), tokens], dim=1) + self.position
        padding = None if bool(valid.all()) else \
            torch.cat([torch.zeros(n, 1, dtype=torch.bool, device=valid.device), ~valid], dim=1)
        return self._pooled(self.encoder(tokens, src_key_padding_mask=padding)[:, 0])

    def _pooled(self, c: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return c, self.head(c)

    def project_tokens(self, tokens: torch.Tensor) -> torch.Tensor:
        """The first layer's query, key and value projections (..., 3 d_model) of step tokens (..., d_model).

        Without bias or position: a token's part of the projection is the same wherever in the window it
        stands, so `OnlinePredictor` computes it once, when its step is pushed.
        """
        return tokens @ self.encoder.layers[0].self_attn.in_proj_weight.T

    def encode_projected(self, tokens: torch.Tensor, token_qkv: torch.Tensor,
                         valid: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(c, logits) in eval mode, from the window's tokens (N, window, D) and their `project_tokens`.

        Layer 0's input at window position i is token + position[i], and its projections are linear in it:
        (token + position) W + b = token W + (position W + b). So only the summary's and the positions' part
        is projected here; the tokens' part comes in. Every layer but the last runs whole (post-norm:
        attention, residual, norm, feed-forward, residual, norm); the last computes only the summary token's
        output, which is c. Full windows (all but the first steps of an episode) need no mask.
        """
        n = tokens.shape[0]
        x = torch.cat([self.summary.expand(n, -1, -1), tokens], dim=1) + self.position  # (N, S, D)
        first = self.encoder.layers[0].self_attn
        fixed = torch.cat([self.summary, torch.zeros_like(self.position[:, 1:])], dim=1) + self.position
        qkv = torch.nn.functional.linear(fixed, first.in_proj_weight, first.in_proj_bias).repeat(n, 1, 1)
        qkv[:, 1:] += token_qkv  # (N, S, 3D)
        mask = None if bool(valid.all()) else \
            torch.cat([torch.ones(n, 1, dtype=torch.bool, device=valid.device), valid], dim=1)[:, None, None]
        layers = self.encoder.layers
        for index, layer in enumerate(layers):
            if index == len(layers) - 1:
                return self._pooled(_layer_output(layer, x, qkv if index == 0 else None, mask, summary_only=True))
            if index > 0:
                qkv = torch.nn.functional.linear(x, layer.self_attn.in_proj_weight, layer.self_attn.in_proj_bias)
            x = _layer_output(layer, x, qkv, mask, summary_only=False)
        raise AssertionError("a predictor has at least one layer")


def _layer_output(layer: nn.TransformerEncoderLayer, x: torch.Tensor, qkv: torch.Tensor | None,
                  mask: torch.Tensor | None, *, summary_only: bool) -> torch.Tensor:
    """A post-norm encoder layer in eval mode on x (N, S, D), given its projections (N, S, 3D) or None.

    `summary_only`: the output at position 0 alone, (N, D); else the whole output (N, S, D). `mask` (N, 1, 1,
    S) is True where a key may be attended to.
    """
    attention = layer.self_attn
    n, s, d = x.shape
    heads = attention.num_heads
    if qkv is None:  # only the summary's query is needed, and every position's key and value
        w, b = attention.in_proj_weight, attention.in_proj_bias
        q = torch.nn.functional.linear(x[:, :1], w[:d], b[:d])
        k, v = torch.nn.functional.linear(x, w[d:], b[d:]).split(d, dim=-1)
    else:
        q, k, v = qkv.split(d, dim=-1)
        if summary_only:
            q = q[:, :1]
    rows = q.shape[1]

    def split_heads(t: torch.Tensor) -> torch.Tensor:
        return t.reshape(n, -1, heads, d // heads).transpose(1, 2)  # (N, H, S, D / H)

    attended = torch.nn.functional.scaled_dot_product_attention(split_heads(q), split_heads(k), split_heads(v),
                                                                attn_mask=mask)
    attended = torch.nn.functional.linear(attended.transpose(1, 2).reshape(n, rows, d), attention.out_proj.weight,
                                          attention.out_proj.bias)
    y = layer.norm1((x[:, :1] if summary_only else x) + attended)
    y = layer.norm2(y + layer.linear2(layer.activation(layer.linear1(y))))
    return y[:, 0] if summary_only else y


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
        """Recompute the cached step tokens and their projections from `features` (after it was set directly)."""
        self.tokens = self.model.tokens(self.features)
        self.token_qkv = self.model.project_tokens(self.tokens)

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
        self.token_qkv = torch.cat([self.token_qkv[:, 1:], self.model.project_tokens(token)[:, None]], dim=1)

    @torch.no_grad()
    def current(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(c_t (B, d_model), p_t (B, M)) for the window as it stands."""
        c, logits = self.model.encode_projected(self.tokens, self.token_qkv, self.valid)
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
    """(model in eval mode, quality scores S(m), meta) of a predictor directory (`training.predictor` output).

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
