"""``shopvrb2 tables``: the evaluations behind the paper's Table II (CLIER, full system) and Table III
(module ablations with ground truth), plus the ``--disturb`` robustness rows, in one command.

Every row is one seeded run of ``clier`` on a dataset's reproducible test split through the ordinary
evaluator, so each row's folder is a leaderboard submission that ``shopvrb2 verify`` accepts (the
ablations are unranked, as their grants make them). The rows are data (:data:`ROWS`); a row whose agent
cannot run its track or its ablation (a checkpoint without perception, say) fails with one line in
the output and on the console, and the command exits 1, rather than being skipped. The paper's numbers
(``/shared/seed``: Table II and Table III; YCB-VRB sim, mean of 3 runs) stand next to ours.
"""

from __future__ import annotations

import json
import subprocess
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from shopvrb2.evaluator.metrics import Summary, family_order
from shopvrb2.io.layout import atomic_write_text

DATASETS = ("shop-vrb2", "ycb-vrb")

#: Table II (left) of the paper: success [%] per family, SHOP-VRB2 sim and YCB-VRB sim.
PAPER_TABLE_II = {
    "measure_weight_single": (74.0, 66.7), "measure_weight_multi": (65.0, 100.0), "pick_up_weight": (49.0, 100.0),
    "move_single": (76.0, 66.7), "remove": (47.0, 100.0), "move_weight": (23.0, 100.0), "stack": (56.0, 66.7),
    "stack_weight": (31.0, 33.3), "stack_three": (0.0, 66.7), "stack_order": (18.0, 66.7), "overall": (43.9, 76.7),
}


@dataclass(frozen=True)
class Row:
    """One evaluation: which table, dataset and track, which modules are replaced by ground truth
    (``gt``: pose, attributes, program, planner) and the paper's figure for it (YCB-VRB sim), if any."""

    id: str
    table: str  # "II", "III" or "robustness"
    dataset: str
    track: str
    gt: tuple[str, ...] = ()
    disturb: bool = False
    paper: float | None = None
    what: str = ""


def _rows() -> tuple[Row, ...]:
    rows = []
    for d in DATASETS:
        ycb = d == "ycb-vrb"
        short = "ycb" if ycb else "shop"
        rows += [
            Row(f"{short}-full", "II", d, "vision", (), paper=76.7 if ycb else 43.9,
                what="full CLIER: perception, program generator, planner"),
            Row(f"{short}-state", "III", d, "state", (), paper=86.7 if ycb else None,
                what="GT pose and attributes (the state track), learned reasoning"),
            Row(f"{short}-state-gt-program", "III", d, "state", ("program",),
                what="GT pose, attributes and program; learned planner"),
            Row(f"{short}-state-gt-reasoning", "III", d, "state", ("program", "planner"),
                what="GT pose, attributes and reasoning (the oracle's planner)"),
            Row(f"{short}-vision-gt-pose-attributes", "III", d, "vision", ("pose", "attributes"),
                paper=86.7 if ycb else None, what="vision track with GT pose and attributes, learned reasoning"),
            Row(f"{short}-vision-gt-attributes-reasoning", "III", d, "vision", ("attributes", "program", "planner"),
                paper=90.0 if ycb else None, what="pose inference with GT attributes and GT reasoning"),
            Row(f"{short}-vision-gt-reasoning", "III", d, "vision", ("program", "planner"),
                paper=90.0 if ycb else None, what="pose and attribute inference with GT reasoning"),
            Row(f"{short}-vision-disturb", "robustness", d, "vision", (), disturb=True,
                what="full CLIER on the --disturb track (one push, drop or scale bias per episode)"),
            Row(f"{short}-state-disturb", "robustness", d, "state", (), disturb=True,
                what="learned reasoning (GT pose and attributes) on the --disturb track"),
        ]
    return tuple(rows)


ROWS = _rows()


@dataclass
class Outcome:
    """A row's result: its summary (None when it could not run) and why not."""

    row: Row
    summary: Summary | None = None
    error: str = ""
    seconds: float = 0.0
    folder: str = ""


def agent_tracks() -> tuple[str, ...]:
    from shopvrb2.baselines.clier.agent import ClierAgent

    return ClierAgent.tracks


def cannot_run(row: Row, data: dict[str, Path]) -> str:
    """Why ``row`` cannot run here ('' when it can)."""
    if row.dataset not in data:
        return f"no {row.dataset} dataset given (--{row.dataset} DIR)"
    if row.track not in agent_tracks():
        return f"the clier agent of this checkout runs only the {', '.join(agent_tracks())} track"
    from shopvrb2.baselines.clier.agent import GT_PARTS

    unknown = [g for g in row.gt if g not in GT_PARTS]
    if unknown:
        return f"--gt {unknown[0]} is not a clier ablation of this checkout (it has: {', '.join(GT_PARTS)})"
    return ""


def checkout_commit() -> str:
    """The git commit of the checkout this module runs from, ``-dirty`` appended when tracked files have
    uncommitted changes; '' when it is not in a git checkout (an installed wheel, say)."""
    here = Path(__file__).resolve()

    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(here.parent), *args], capture_output=True, text=True,
                              check=True, timeout=30).stdout.strip()

    try:
        git("ls-files", "--error-unmatch", here.name)  # this file is the checkout's, not a copy inside it
        head = git("rev-parse", "HEAD")
        return head + ("-dirty" if git("status", "--porcelain", "--untracked-files=no") else "")
    except (OSError, subprocess.SubprocessError):
        return ""


def run_row(row: Row, root: Path, out: Path, *, episodes: int | None, seed: int, workers: int,
            checkpoint: Path | None) -> Summary:
    """Evaluate one row into ``out`` (a submission folder) and return its summary."""
    from shopvrb2.baselines.clier.command import configure_evaluation
    from shopvrb2.evaluator.evaluate import EvaluationConfig, evaluate, write_reports

    note, grants = configure_evaluation(checkpoint, ",".join(row.gt), row.dataset if row.track == "vision" else None)
    config = EvaluationConfig(agent="clier", root=str(root), split="test", track=row.track, seed=seed,
                              disturb=row.disturb, episodes=episodes, agent_version=note,
                              grants=tuple(grants), name=f"clier {row.id}", commit=checkout_commit())
    run = evaluate(config, out, workers=workers)
    return write_reports(run, workers, "local")


def run_tables(rows: list[Row], data: dict[str, Path], out: Path, *, episodes: int | None = None, seed: int = 0,
               workers: int = 1, checkpoint: Path | None = None,
               on_row: Callable[[Outcome], None] | None = None) -> list[Outcome]:
    """Run every row (one seeded run each) and write ``OUT/tables.md`` and ``OUT/tables.json``."""
    import time

    outcomes = []
    for row in rows:
        outcome = Outcome(row, error=cannot_run(row, data))
        if not outcome.error:
            start = time.perf_counter()
            outcome.folder = str(out / row.id)
            outcome.summary = run_row(row, data[row.dataset], out / row.id, episodes=episodes, seed=seed,
                                      workers=workers, checkpoint=checkpoint)
            outcome.seconds = round(time.perf_counter() - start, 1)
        outcomes.append(outcome)
        if on_row:
            on_row(outcome)
    atomic_write_text(out / "tables.md", render_markdown(outcomes, episodes, seed))
    atomic_write_text(out / "tables.json", json.dumps([{
        "row": asdict(o.row), "error": o.error, "seconds": o.seconds, "submission": o.folder,
        "summary": json.loads(o.summary.to_json()) if o.summary else None} for o in outcomes], indent=2) + "\n")
    return outcomes


def _cell(summary: Summary | None, family: str | None = None) -> str:
    if summary is None:
        return "not run"
    rate = summary.overall if family is None else summary.family(family)
    if rate is None:
        return "–"
    return f"{100 * rate.rate:.1f} [{100 * rate.ci_low:.1f}, {100 * rate.ci_high:.1f}] (n={rate.n})"


def _paper(value: float | None) -> str:
    return "–" if value is None else f"{value:.1f}"


def render_markdown(outcomes: list[Outcome], episodes: int | None, seed: int) -> str:
    """Tables II, III and the robustness row as Markdown: ours (success %, 95 % Wilson interval, n) and the paper's."""
    scope = "every test episode" if episodes is None else f"the first {episodes} test episodes"
    lines = [f"# CLIER: the paper's Tables II and III, reproduced ({scope}, evaluation seed {seed})", "",
             "One seeded run per row (no best-of-N); success [%] with its 95 % Wilson interval and the number of "
             "episodes. Paper: mean of 3 runs (Table III: YCB-VRB sim only). Each row's submission folder is "
             "beside this file (`shopvrb2 verify ROW --data DIR`).", ""]
    failed = [o for o in outcomes if o.error]
    by_table = {t: [o for o in outcomes if o.row.table == t] for t in ("II", "III", "robustness")}
    full = {o.row.dataset: o for o in by_table["II"]}
    if full:
        lines += ["## Table II: full CLIER (vision track), success per family [%]", "",
                  "| family | " + " | ".join(f"{d} ours | {d} paper" for d in full) + " |",
                  "|---|" + "---|---|" * len(full)]
        families = [f for f in family_order() if f in PAPER_TABLE_II]
        for family in [*families, None]:
            key = family or "overall"
            cells = [f"{_cell(o.summary, family)} | {_paper(PAPER_TABLE_II[key][DATASETS.index(d)])}"
                     for d, o in full.items()]
            lines.append(f"| {family or '**overall**'} | " + " | ".join(cells) + " |")
        lines.append("")
    for table, title in (("III", "## Table III: ablations (modules replaced by ground truth), success [%]"),
                         ("robustness", "## Robustness: the --disturb track, reported separately")):
        if not by_table[table]:
            continue
        lines += [title, "", "| row | dataset | track | ground truth | ours | paper (YCB sim) |", "|---|---|---|---|---|---|"]
        for o in by_table[table]:
            lines.append(f"| `{o.row.id}`: {o.row.what} | {o.row.dataset} | {o.row.track}{' --disturb' * o.row.disturb} "
                         f"| {', '.join(o.row.gt) or 'none'} | {_cell(o.summary)} | {_paper(o.row.paper)} |")
        lines.append("")
    if failed:
        lines += ["## Rows not run", ""] + [f"- `{o.row.id}`: {o.error}" for o in failed] + [""]
    return "\n".join(lines)
