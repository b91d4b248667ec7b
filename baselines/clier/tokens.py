"""Vocabularies: instruction words and program tokens (whole function strings, e.g. ``filter_colour[red]``)."""

from __future__ import annotations

import re
from collections.abc import Iterable

PAD, START, END, UNK = "<NULL>", "<START>", "<END>", "<UNK>"
SPECIALS = (PAD, START, END, UNK)
_WORD = re.compile(r"[a-z0-9]+|[^\sa-z0-9]")


def words(instruction: str) -> list[str]:
    """Lower-cased words and punctuation marks."""
    return _WORD.findall(instruction.lower())


class Vocabulary:
    """Token ↔ index, with the four special tokens first."""

    def __init__(self, tokens: Iterable[str]) -> None:
        self.tokens = list(SPECIALS) + sorted(set(tokens) - set(SPECIALS))
        self.index = {t: i for i, t in enumerate(self.tokens)}

    @classmethod
    def from_listed(cls, tokens: list[str]) -> Vocabulary:
        """A vocabulary with exactly ``tokens`` in that order (as a checkpoint card lists them)."""
        vocab = cls([])
        vocab.tokens, vocab.index = list(tokens), {t: i for i, t in enumerate(tokens)}
        return vocab

    def __len__(self) -> int:
        return len(self.tokens)

    def encode(self, tokens: list[str]) -> list[int]:
        unk = self.index[UNK]
        return [self.index.get(t, unk) for t in tokens]

    def decode(self, ids: Iterable[int]) -> list[str]:
        return [self.tokens[i] for i in ids]
