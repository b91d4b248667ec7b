"""CLIER, the reference baseline (state track, part 1): learned instruction → program and action planner.

``shopvrb2 evaluate clier`` runs :class:`ClierAgent` with the checkpoints shipped in ``checkpoints/``;
``shopvrb2 train clier`` retrains them. See docs/baselines.md. torch is imported only when the agent or
the training code is used (``pip install shopvrb2[torch]``).
"""

__all__ = ["ClierAgent"]


def __getattr__(name: str):
    if name == "ClierAgent":
        from shopvrb2.baselines.clier.agent import ClierAgent

        return ClierAgent
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
