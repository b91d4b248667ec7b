"""Aggregate evaluated episodes into the numbers of the paper's Table II, plus efficiency and robustness.

:func:`summarize` turns :class:`~shopvrb2.records.EpisodeResult` rows into a frozen :class:`Summary`:
overall and per-family success with 95 % Wilson intervals, the distribution of exit codes and of outcome
categories (the rows of Table II, right), and how many primitives, measurements and simulated seconds the
successful episodes used. Rates and shares are fractions in [0, 1]; reports turn them into percent.
"""

from __future__ import annotations

import math
import statistics
from collections import Counter
from functools import cache

from pydantic import Field

from shopvrb2.errors import InvalidInputError
from shopvrb2.evaluator.codes import CATEGORIES, CODE_INFO, ExitCode
from shopvrb2.records import EpisodeResult, Record

Z_95 = 1.959963984540054  # standard normal quantile for a two-sided 95 % interval


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion; (0, 1) when ``n`` is 0 (no information)."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    low = 0.0 if successes == 0 else max(0.0, centre - half)  # exact bounds where rounding would miss them
    high = 1.0 if successes == n else min(1.0, centre + half)
    return low, high


@cache
def family_order() -> tuple[str, ...]:
    """The task families in Table I order, then the extension families (as the template files order them)."""
    from shopvrb2.generators.templates import builtin_templates, extension_names

    return tuple(t.family for t in builtin_templates(tuple(extension_names())))


def family_key(family: str) -> tuple[int, str]:
    """Sort key putting families in :func:`family_order`, unknown ones last by name."""
    order = family_order()
    return (order.index(family) if family in order else len(order), family)


class Rate(Record):
    """Successes out of ``n`` with a 95 % Wilson interval."""

    n: int
    successes: int
    rate: float
    ci_low: float
    ci_high: float

    @classmethod
    def of(cls, successes: int, n: int) -> Rate:
        low, high = wilson_interval(successes, n)
        return cls(n=n, successes=successes, rate=successes / n if n else 0.0, ci_low=low, ci_high=high)


class FamilyRate(Rate):
    """The success of one task family."""

    family: str


class Share(Record):
    """How many episodes ended in one exit code or outcome category, and their fraction of all episodes."""

    name: str
    count: int
    share: float


class Efficiency(Record):
    """Medians over the successful episodes (None when there are none)."""

    episodes: int = Field(description="successful episodes the medians are over")
    median_primitives: float | None
    median_measurements: float | None
    median_oracle_ratio: float | None = Field(
        description="primitives / oracle_primitives, over successful episodes with a known oracle length"
    )
    median_sim_seconds: float | None


class Summary(Record):
    """Table II for one set of episodes; ``by_disturbance`` holds one Summary per disturbance kind."""

    scope: str = Field(description="'all', 'undisturbed', or the disturbance kind of a by_disturbance entry")
    overall: Rate
    families: tuple[FamilyRate, ...] = Field(description="in Table I order; only the families present")
    codes: tuple[Share, ...] = Field(description="every ExitCode, in enum order, zeros included")
    categories: tuple[Share, ...] = Field(description="every outcome category (row of Table II, right)")
    efficiency: Efficiency
    by_disturbance: dict[str, Summary] = Field(default_factory=dict)

    def family(self, name: str) -> FamilyRate | None:
        """The row of one family; None when no episode of it was run."""
        return next((f for f in self.families if f.family == name), None)

    def to_json(self) -> str:
        """The JSON text of ``summary.json`` (``Summary.model_validate_json`` reads it back)."""
        return self.model_dump_json(indent=2)


def summarize(results: list[EpisodeResult]) -> Summary:
    """Summarize evaluated episodes.

    When no episode is disturbed the summary covers all of them (scope 'all'). When some are,
    ``by_disturbance`` has one summary per disturbance kind computed over that kind's episodes only, and
    the top level covers the undisturbed episodes (scope 'undisturbed'), so that clean and disturbed
    success rates are never pooled; if every episode is disturbed, the top level pools them (scope 'all').
    An episode whose ``code`` is not an :class:`ExitCode` value, or whose ``success`` contradicts its code,
    raises :class:`InvalidInputError`.
    """
    kinds = sorted({r.disturbance for r in results} - {""})
    clean = [r for r in results if not r.disturbance]
    if not kinds:
        return _summarize(results, "all")
    by_kind = {k: _summarize([r for r in results if r.disturbance == k], k) for k in kinds}
    top = _summarize(clean, "undisturbed") if clean else _summarize(results, "all")
    return top.model_copy(update={"by_disturbance": by_kind})


def _summarize(results: list[EpisodeResult], scope: str) -> Summary:
    codes = Counter(_code(r) for r in results)
    categories = Counter({c: 0 for c in CATEGORIES})
    for code, count in codes.items():
        categories[CODE_INFO[code].category] += count
    n = len(results)
    return Summary(
        scope=scope,
        overall=Rate.of(sum(r.success for r in results), n),
        families=tuple(_families(results)),
        codes=tuple(Share(name=c.value, count=codes[c], share=codes[c] / n if n else 0.0) for c in ExitCode),
        categories=tuple(
            Share(name=c, count=categories[c], share=categories[c] / n if n else 0.0) for c in CATEGORIES
        ),
        efficiency=_efficiency([r for r in results if r.success]),
    )


def _code(result: EpisodeResult) -> ExitCode:
    try:
        code = ExitCode(result.code)
    except ValueError:
        known = ", ".join(c.value for c in ExitCode)
        raise InvalidInputError(
            f"episode {result.scene_id!r}: unknown exit code {result.code!r}; known: {known}"
        ) from None
    if code.success != result.success:
        raise InvalidInputError(
            f"episode {result.scene_id!r}: success={result.success} contradicts exit code {code.value!r}"
        )
    return code


def _families(results: list[EpisodeResult]) -> list[FamilyRate]:
    groups: dict[str, list[EpisodeResult]] = {}
    for r in results:
        groups.setdefault(r.family, []).append(r)
    return [
        FamilyRate(family=f, **Rate.of(sum(r.success for r in groups[f]), len(groups[f])).model_dump())
        for f in sorted(groups, key=family_key)
    ]


def _median(values: list[float]) -> float | None:
    return float(statistics.median(values)) if values else None


def _efficiency(successes: list[EpisodeResult]) -> Efficiency:
    return Efficiency(
        episodes=len(successes),
        median_primitives=_median([r.primitives for r in successes]),
        median_measurements=_median([r.measurements for r in successes]),
        median_oracle_ratio=_median(
            [r.primitives / r.oracle_primitives for r in successes if r.oracle_primitives > 0]
        ),
        median_sim_seconds=_median([r.sim_seconds for r in successes]),
    )
