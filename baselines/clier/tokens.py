"""Vocabularies and the instruction normaliser: instruction words and program tokens (whole function strings,
e.g. ``filter_colour[red]``).

The normaliser lower-cases, drops punctuation and splits a plural noun into its singular and a ``<PL>``
marker (``mugs`` → ``mug <PL>``), so the number of a noun phrase survives when the noun itself is hidden
or unknown. Which words are plurals is learned from the training instructions alone: a word is split when
its singular also occurs there and the project's pluraliser maps one onto the other.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable

from shopvrb2.generators.language import plural

PAD, START, END, UNK = "<NULL>", "<START>", "<END>", "<UNK>"
SPECIALS = (PAD, START, END, UNK)
PLURAL = "<PL>"
TOKENISER = "lower-nopunct-plural-v2"  # recorded on the card; another normaliser's checkpoint is refused
_WORD = re.compile(r"[a-z0-9]+")


def raw_words(instruction: str) -> list[str]:
    """Lower-cased words, punctuation dropped."""
    return _WORD.findall(instruction.lower())


def plural_map(texts: Iterable[str]) -> dict[str, str]:
    """plural → singular for every word of ``texts`` whose singular also occurs in them."""
    seen = {w for text in texts for w in raw_words(text)}
    return {plural(w): w for w in sorted(seen) if plural(w) in seen and plural(w) != w}


def words(instruction: str, plurals: dict[str, str] | None = None) -> list[str]:
    """The normalised words of an instruction (plurals split by ``plurals`` when given)."""
    out = []
    for w in raw_words(instruction):
        out.extend((plurals[w], PLURAL) if plurals and w in plurals else (w,))
    return out


def value_words(pairs: Iterable[tuple[list[str], list[str]]], threshold: float = 0.7, minimum: int = 5) -> set[str]:
    """Words that carry a program value (a name, colour, material, side, weight specifier): those whose
    instructions contain that value's token in at least ``threshold`` of their ``minimum`` or more
    occurrences. Learned from the training pairs (normalised words, program tokens) alone."""
    count: Counter = Counter()
    together: Counter = Counter()
    for text, program in pairs:
        values = {t[t.index("[") + 1:-1] for t in program if "[" in t}
        for w in set(text):
            count[w] += 1
            together.update((w, v) for v in values)
    best: dict[str, int] = {}
    for (w, _), n in together.items():
        best[w] = max(best.get(w, 0), n)
    return {w for w, n in count.items() if n >= minimum and best.get(w, 0) >= threshold * n}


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
