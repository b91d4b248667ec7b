"""Show a :class:`~shopvrb2.evaluator.metrics.Summary` as the paper's Table II: rich tables on the
terminal, and a self-contained HTML report (tables and inline SVG plots) next to the results."""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import jinja2
import matplotlib
from markupsafe import Markup
from matplotlib.figure import Figure
from rich.console import Console
from rich.table import Column, Table

from shopvrb2.evaluator.codes import CODE_INFO, ExitCode
from shopvrb2.evaluator.metrics import Efficiency, FamilyRate, Rate, Summary, family_key
from shopvrb2.io.layout import atomic_write_text
from shopvrb2.records import EpisodeResult, SubmissionMetadata

SUCCESS_CATEGORIES = frozenset(CODE_INFO[c].category for c in ExitCode if c.success)  # bold, as in Table II
_TEMPLATES = Path(__file__).parent / "templates"


def pct(fraction: float) -> str:
    """A fraction as a percentage with one decimal, e.g. 0.439 → '43.9'."""
    return f"{100 * fraction:.1f}"


def ci(rate: Rate) -> str:
    """The 95 % interval of a rate in percent, e.g. '38.2–49.7'."""
    return f"{pct(rate.ci_low)}–{pct(rate.ci_high)}"


def efficiency_line(eff: Efficiency) -> str:
    """One sentence on what the successful episodes used."""
    if not eff.episodes:
        return "Efficiency: no successful episodes."
    ratio = (
        "oracle length unknown"
        if eff.median_oracle_ratio is None
        else f"{eff.median_oracle_ratio:.2f}× the oracle"
    )
    return (
        f"Efficiency (median over {eff.episodes} successful episodes): primitives {eff.median_primitives:g} "
        f"({ratio}), measurements {eff.median_measurements:g}, simulated time {eff.median_sim_seconds:.1f} s."
    )


def template_environment() -> jinja2.Environment:
    """The jinja2 environment of the evaluator's HTML templates, with the ``pct`` and ``ci`` filters."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(_TEMPLATES),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.filters.update(pct=pct, ci=ci)
    return env


@dataclass(frozen=True)
class _Grid:
    """Success per family and outcome shares side by side, one column per scope (undisturbed, push, ...)."""

    scopes: list[str]
    families: list[tuple[str, list[FamilyRate | None]]]
    overall: list[Rate]
    categories: list[tuple[str, list[float]]]


def _grid(summary: Summary) -> _Grid:
    parts = [summary, *summary.by_disturbance.values()]
    names = sorted({f.family for s in parts for f in s.families}, key=family_key)
    return _Grid(
        scopes=[s.scope for s in parts],
        families=[(name, [s.family(name) for s in parts]) for name in names],
        overall=[s.overall for s in parts],
        categories=[
            (c.name, [s.categories[k].share for s in parts]) for k, c in enumerate(summary.categories)
        ],
    )


def _num(header: str) -> Column:
    return Column(header, justify="right")


def print_tables(summary: Summary, console: Console) -> None:
    """Print the success-per-family and outcome tables (Table II), an efficiency line, and robustness
    tables (one column per disturbance kind) when the episodes were disturbed."""
    title = f"Success [%] — {summary.scope} episodes"
    success = Table("Task family", _num("n"), _num("Success %"), _num("95 % CI"), title=title)
    for f in summary.families:
        success.add_row(f.family, str(f.n), pct(f.rate), ci(f))
    success.add_section()
    success.add_row(
        "Overall", str(summary.overall.n), pct(summary.overall.rate), ci(summary.overall), style="bold"
    )
    outcome = Table("Outcome", _num("Count"), _num("%"), title="Outcome / failure type [%]")
    for c in summary.categories:
        outcome.add_row(
            c.name, str(c.count), pct(c.share), style="bold" if c.name in SUCCESS_CATEGORIES else None
        )
    console.print(success)
    console.print(outcome)
    console.print(efficiency_line(summary.efficiency))
    if not summary.by_disturbance:
        return
    grid = _grid(summary)
    robust = Table("Task family", *map(_num, grid.scopes), title="Robustness: success [%] per disturbance")
    for name, cells in grid.families:
        robust.add_row(name, *(pct(c.rate) if c else "–" for c in cells))
    robust.add_section()
    robust.add_row("Overall", *(pct(r.rate) for r in grid.overall), style="bold")
    outcomes = Table("Outcome", *map(_num, grid.scopes), title="Robustness: outcome [%] per disturbance")
    for name, shares in grid.categories:
        outcomes.add_row(
            name, *(pct(s) for s in shares), style="bold" if name in SUCCESS_CATEGORIES else None
        )
    console.print(robust)
    console.print(outcomes)
    for kind, part in summary.by_disturbance.items():
        console.print(f"[{kind}] {efficiency_line(part.efficiency)}", markup=False)


_PLOT_RC = {"svg.fonttype": "none", "svg.hashsalt": "shopvrb2", "font.size": 9}  # text stays text; stable ids


def _svg(figure: Figure) -> Markup:
    buffer = io.StringIO()
    figure.savefig(buffer, format="svg", bbox_inches="tight", metadata={"Date": None})
    return Markup(buffer.getvalue()[buffer.getvalue().index("<svg") :])  # drop the XML prolog for inline use


def _grouped_barh(
    labels: list[str],
    series: list[tuple[str, list[float], list[float] | None, list[float] | None]],
    xlabel: str,
    title: str,
    full_scale: bool,
) -> Markup:
    """Horizontal bars, one group per label and one bar per series (name, values, lower and upper errors);
    the axis spans 0–100 % when ``full_scale``, else up to the largest bar."""
    with matplotlib.rc_context(_PLOT_RC):
        figure = Figure(figsize=(6.4, 0.35 * len(labels) * max(1, len(series)) ** 0.5 + 1.2))
        axes = figure.add_subplot()
        height = 0.8 / len(series)
        for k, (name, values, low, high) in enumerate(series):
            ys = [i - 0.4 + height * (k + 0.5) for i in range(len(labels))]
            xerr = None if low is None else [low, high]
            axes.barh(
                ys,
                values,
                height=height,
                xerr=xerr,
                capsize=2,
                error_kw={"ecolor": "0.3", "elinewidth": 0.8},
                label=name,
            )
        axes.set_yticks(range(len(labels)), labels)
        axes.invert_yaxis()
        axes.set_xlim(0, 100 if full_scale else None)
        axes.set_xlabel(xlabel)
        axes.set_title(title)
        if len(series) > 1:
            axes.legend(loc="lower right")
        return _svg(figure)


def _family_plot(grid: _Grid) -> Markup:
    series = []
    for k, scope in enumerate(grid.scopes):
        rows = [cells[k] for _, cells in grid.families]
        rates = [100 * r.rate if r else 0.0 for r in rows]
        low = [100 * (r.rate - r.ci_low) if r else 0.0 for r in rows]
        high = [100 * (r.ci_high - r.rate) if r else 0.0 for r in rows]
        series.append((scope, rates, low, high))
    return _grouped_barh(
        [name for name, _ in grid.families],
        series,
        "success [%] (95 % Wilson interval)",
        "Success rate per task family",
        full_scale=True,
    )


def _category_plot(grid: _Grid) -> Markup:
    series = [
        (scope, [100 * shares[k] for _, shares in grid.categories], None, None)
        for k, scope in enumerate(grid.scopes)
    ]
    return _grouped_barh(
        [name for name, _ in grid.categories],
        series,
        "episodes [%]",
        "Outcome / failure type",
        full_scale=False,
    )


def write_html_report(
    summary: Summary, results: list[EpisodeResult], metadata: SubmissionMetadata, path: Path
) -> Path:
    """Write one self-contained HTML report (tables, two inline SVG plots, the failed episodes) atomically;
    a generalisation-level split is named with what it holds out."""
    from shopvrb2.generators.levels import load_levels

    grid = _grid(summary)
    level = next((lv for lv in load_levels() if lv.name == metadata.split), None)
    html = (
        template_environment()
        .get_template("report.html.j2")
        .render(
            summary=summary,
            metadata=metadata,
            grid=grid,
            success_categories=SUCCESS_CATEGORIES,
            efficiency_line=efficiency_line,
            failures=[r for r in results if not r.success],
            code_info={c.value: c.info for c in ExitCode},
            family_plot=_family_plot(grid),
            category_plot=_category_plot(grid),
            level=level,
        )
    )
    path = Path(path)
    atomic_write_text(path, html)
    return path
