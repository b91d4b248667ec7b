"""CLIER's two learned modules (plain torch): the instruction → program seq2seq and the action planner."""

from __future__ import annotations

import torch
from torch import nn


class ProgramGenerator(nn.Module):
    """Seq2seq with attention: a bidirectional LSTM encoder over the instruction words and an LSTM decoder
    over program tokens with dot-product attention (the authors' structure, scaled down for a CPU)."""

    def __init__(self, n_words: int, n_tokens: int, embed: int = 64, hidden: int = 128) -> None:
        super().__init__()
        self.config = {"n_words": n_words, "n_tokens": n_tokens, "embed": embed, "hidden": hidden}
        self.word_embedding = nn.Embedding(n_words, embed, padding_idx=0)
        self.encoder = nn.LSTM(embed, hidden, batch_first=True, bidirectional=True)
        self.token_embedding = nn.Embedding(n_tokens, embed, padding_idx=0)
        self.decoder = nn.LSTMCell(embed, 2 * hidden)
        self.combine = nn.Linear(4 * hidden, 2 * hidden)
        self.output = nn.Linear(2 * hidden, n_tokens)

    def encode(self, words: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        mask = words != 0
        states, (h, c) = self.encoder(self.word_embedding(words))
        state = (torch.cat([h[0], h[1]], dim=-1), torch.cat([c[0], c[1]], dim=-1))
        return states, mask, state

    def step(self, token: torch.Tensor, states: torch.Tensor, mask: torch.Tensor, state):
        h, c = self.decoder(self.token_embedding(token), state)
        scores = torch.einsum("bth,bh->bt", states, h).masked_fill(~mask, float("-inf"))
        context = torch.einsum("bt,bth->bh", scores.softmax(dim=-1), states)
        logits = self.output(torch.tanh(self.combine(torch.cat([context, h], dim=-1))))
        return logits, (h, c)

    def forward(self, words: torch.Tensor, tokens: torch.Tensor) -> torch.Tensor:
        """Teacher-forced logits (B, T-1, n_tokens) for ``tokens`` (B, T) that start with <START>."""
        states, mask, state = self.encode(words)
        logits = []
        for t in range(tokens.shape[1] - 1):
            step_logits, state = self.step(tokens[:, t], states, mask, state)
            logits.append(step_logits)
        return torch.stack(logits, dim=1)

    @torch.no_grad()
    def greedy(self, words: torch.Tensor, start: int, end: int, max_len: int = 32) -> list[list[int]]:
        """Greedy decoding of a batch; each sequence stops at <END> (excluded) or ``max_len`` tokens."""
        states, mask, state = self.encode(words)
        token = torch.full((words.shape[0],), start, dtype=torch.long)
        out: list[list[int]] = [[] for _ in range(words.shape[0])]
        finished = torch.zeros(words.shape[0], dtype=torch.bool)
        for _ in range(max_len):
            logits, state = self.step(token, states, mask, state)
            token = logits.argmax(dim=-1)
            for b in range(len(out)):
                if not finished[b] and token[b] != end:
                    out[b].append(int(token[b]))
            finished |= token == end
            if finished.all():
                break
        return out


class ActionPlanner(nn.Module):
    """A 2-layer transformer encoder over a goal token and one token per object; the goal token's output
    gives the next action, and its query over the object outputs points at the target."""

    def __init__(self, goal_features: int, object_features: int, n_actions: int, d_model: int = 32, heads: int = 2,
                 layers: int = 2, feedforward: int = 64) -> None:
        super().__init__()
        self.config = {"goal_features": goal_features, "object_features": object_features, "n_actions": n_actions,
                       "d_model": d_model, "heads": heads, "layers": layers, "feedforward": feedforward}
        self.goal_in = nn.Linear(goal_features, d_model)
        self.object_in = nn.Linear(object_features, d_model)
        layer = nn.TransformerEncoderLayer(d_model, heads, feedforward, dropout=0.0, batch_first=True)
        self.encoder = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self.action = nn.Linear(d_model, n_actions)
        self.query = nn.Linear(d_model, d_model)
        self.scale = d_model ** -0.5

    def forward(self, goal: torch.Tensor, objects: torch.Tensor, mask: torch.Tensor):
        """(action logits (B, n_actions), target logits (B, N) with absent objects at -inf)."""
        tokens = torch.cat([self.goal_in(goal)[:, None], self.object_in(objects)], dim=1)
        padding = torch.cat([torch.zeros_like(mask[:, :1]), ~mask], dim=1)
        encoded = self.encoder(tokens, src_key_padding_mask=padding)
        head, items = encoded[:, 0], encoded[:, 1:]
        target = torch.einsum("bd,bnd->bn", self.query(head), items) * self.scale
        return self.action(head), target.masked_fill(~mask, float("-inf"))
