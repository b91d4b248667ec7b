"""The ``shopvrb2`` command line: thin typer commands over the library. Known errors become one line + exit 2."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Annotated

import typer
from pydantic import ValidationError
from rich.console import Console
from rich.table import Table

from shopvrb2.errors import ShopVRB2Error

app = typer.Typer(
    help="SHOP-VRB2 / YCB-VRB: generate closed-loop embodied-reasoning benchmarks for robot manipulation in MuJoCo.",
    no_args_is_help=True, pretty_exceptions_enable=False, rich_markup_mode="rich", add_completion=False,
)
console = Console()
err_console = Console(stderr=True)

DatasetOpt = Annotated[str, typer.Option("--dataset", "-d", help="Object set / benchmark: shop-vrb2 or ycb-vrb.")]
OutOpt = Annotated[Path | None, typer.Option("--out", "-o", help="Dataset folder (default: ./shopvrb2-data/DATASET).")]
FormatOpt = Annotated[str, typer.Option("--format", help="Output: human or json.")]
DirArg = Annotated[Path, typer.Argument(help="A dataset folder written by 'shopvrb2 generate'.")]


def _progress(unit: str):
    """A rich progress bar on stderr: description, bar, done/total UNIT, elapsed and remaining time."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    columns = (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn(unit),
               TimeElapsedColumn(), TimeRemainingColumn())
    return Progress(*columns, console=err_console, transient=True)


def _workers(workers: int | None) -> int:
    if workers is not None and workers < 0:
        raise typer.BadParameter(f"--workers must be >= 0, got {workers}")
    return (os.cpu_count() or 1) if workers is None else workers


def _weight_profile(value: str) -> str:
    from shopvrb2.catalog.hidden import WEIGHT_PROFILES

    if value not in WEIGHT_PROFILES:
        raise typer.BadParameter(f"unknown profile {value!r}; use one of {', '.join(WEIGHT_PROFILES)}")
    return value


def _parse_resolution(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise typer.BadParameter(f"expected WIDTHxHEIGHT such as 640x480, got {text!r}") from None
    return width, height


def _parse_ratios(text: str) -> tuple[float, float, float]:
    try:
        parts = tuple(float(v) for v in text.split(":"))
    except ValueError:
        parts = ()
    if len(parts) != 3:
        raise typer.BadParameter(f"expected TRAIN:VAL:TEST such as 10:1:1, got {text!r}")
    return parts  # type: ignore[return-value]


GENERATE_EXAMPLES = """
[bold]Examples[/bold]

  shopvrb2 generate --scenes 50 --out demo          # a small SHOP-VRB2 set in ./demo
  shopvrb2 generate                                 # the full 12000-scene benchmark (2-3.5 h on 2 cores)
  shopvrb2 generate --dataset ycb-vrb               # the 30 YCB-VRB scenes
  shopvrb2 generate --scenes 12000 --workers 8 --resolution 848x480
  shopvrb2 generate --scenes 120 --families +stiffness --out stiff   # adds the stiffness families

Rerun the same command after an interruption: finished shards are kept and the job resumes.
"""


@app.command(epilog=GENERATE_EXAMPLES)
def generate(
    scenes: Annotated[int | None, typer.Option("--scenes", "-n", help="Number of scenes (default: 12000 for shop-vrb2, 30 for ycb-vrb).")] = None,
    out: OutOpt = None,
    seed: Annotated[int, typer.Option(help="Dataset seed: same seed and settings give byte-identical shards.")] = 0,
    workers: Annotated[int | None, typer.Option("--workers", "-w", help="Parallel workers (0 = inline; default: CPU count). Does not change the output.")] = None,
    dataset: DatasetOpt = "shop-vrb2",
    resolution: Annotated[str, typer.Option(help="Image size WIDTHxHEIGHT (848x480 matches MuBlE).")] = "640x480",
    split_ratios: Annotated[str | None, typer.Option(help="TRAIN:VAL:TEST proportions (default: 10:1:1; ycb-vrb: 0:0:1).")] = None,
    shard_size: Annotated[int, typer.Option(help="Scenes per Parquet shard.")] = 100,
    executor: Annotated[str, typer.Option(help="Where work runs: local (process pool) or ray.")] = "local",
    families: Annotated[str, typer.Option(help="Task families: all (the 10 of Table I), +stiffness (adds the stiffness extension), or a comma list of names.")] = "all",
    sequences: Annotated[bool, typer.Option(help="Run the oracle on every scene and write its demonstration keyframes (sequences/).")] = True,
    keyframe_format: Annotated[str, typer.Option(help="Keyframe RGB encoding: jpeg (quality 95) or png (lossless; slower, 4x the bytes). Depth is always 16-bit PNG.")] = "jpeg",
    weights: Annotated[str, typer.Option("--weights", help="Hidden-property profile: default (contents, wall and density variation, soft/firm variants; tasks balanced against appearance) or muble (the original SHOP-VRB2 rule, for comparison with the paper).")] = "default",
) -> None:
    """Generate scenes (sample, place, settle in MuJoCo, render RGB-D + masks) into Parquet splits."""
    from shopvrb2.catalog import OBJECT_SETS
    from shopvrb2.generators.config import DEFAULT_SCENES, DEFAULT_SPLIT_RATIOS, GenerateConfig, SceneSettings
    from shopvrb2.generators.pipeline import generate as run

    OBJECT_SETS.get(dataset)
    width, height = _parse_resolution(resolution)
    config = GenerateConfig(
        dataset=dataset, scenes=DEFAULT_SCENES[dataset] if scenes is None else scenes, seed=seed,
        split_ratios=_parse_ratios(split_ratios) if split_ratios else DEFAULT_SPLIT_RATIOS[dataset],
        shard_size=shard_size, families=families, sequences=sequences,
        scene=SceneSettings(width=width, height=height, weight_profile=_weight_profile(weights)),
        keyframe_format=keyframe_format,
    )
    n_workers = _workers(workers)
    out = out or Path("shopvrb2-data") / dataset
    with _progress("scenes") as progress:
        bar = progress.add_task(f"generating {dataset}", total=None)

        def on_start(todo: int, done: int) -> None:
            progress.update(bar, total=todo + done, completed=done)

        summary = run(config, out, workers=n_workers, executor=executor,
                      on_start=on_start, on_shard=lambda r: progress.advance(bar, r.task.stop - r.task.start))
    table = Table(title=f"{dataset} → {out}", show_header=True)
    for column in ("split", "scenes"):
        table.add_column(column)
    for split, n in summary.counts.items():
        table.add_row(split, str(n))
    console.print(table)
    console.print(f"made {summary.made} scenes in {summary.seconds:.1f} s ({summary.scenes_per_second:.2f} scenes/s), "
                  f"{summary.skipped} already done; {summary.resampled_fraction:.1%} needed re-sampling")
    if summary.outcomes:
        console.print(f"oracle demonstrations: {summary.demonstration_success:.1%} of {len(summary.outcomes)} succeeded")


@app.command()
def info(root: DirArg, format: FormatOpt = "human") -> None:
    """Counts, attribute and weight distributions and split sizes of a dataset."""
    from shopvrb2.io.stats import dataset_stats

    stats = dataset_stats(root)
    if format == "json":
        console.print_json(json.dumps(stats))
        return
    console.print(f"[bold]{stats['dataset']}[/bold]  {stats['scenes']} scenes in {stats['shards']} shards, seed {stats['seed']}, "
                  f"format {stats['format_version']}")
    console.print("splits: " + ", ".join(f"{k} {v}" for k, v in stats["splits"].items()))
    console.print("objects per scene: " + ", ".join(f"{k}: {v}" for k, v in stats["objects_per_scene"].items())
                  + "   table halves: " + ", ".join(f"{k} {v}" for k, v in stats["table_halves"].items())
                  + f"   re-sampled: {stats['resampled_fraction']:.1%}")
    console.print("[bold]families[/bold]: " + ", ".join(f"{k} {v}" for k, v in stats["families"].items()))
    console.print("object set re-drawn for the family: " + ", ".join(
        f"{k} {v:.0%}" for k, v in stats["family_resampled_fraction"].items()))
    w, p = stats["instruction_words"], stats["program_nodes"]
    if w:
        console.print(f"instruction words: {w['min']}–{w['max']} (median {w['median']:g}); vocabulary {stats['vocabulary_size']} words"
                      + (f"; program nodes: {p['min']}–{p['max']} (median {p['median']:g})" if p else ""))
    for attribute, counts in stats["attributes"].items():
        console.print(f"[bold]{attribute}[/bold]: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    weights = Table(title="weights (g)")
    for column in ("name", "count", "min", "median", "max"):
        weights.add_column(column, justify="right" if column != "name" else "left")
    for name, w in stats["weights_g"].items():
        weights.add_row(name, str(w["count"]), f"{w['min']:.1f}", f"{w['median']:.1f}", f"{w['max']:.1f}")
    console.print(weights)


@app.command()
def show(
    root: DirArg,
    scene: Annotated[int, typer.Option("--scene", "-k", help="Global scene index (train, then val, then test).")] = 0,
    out: Annotated[Path | None, typer.Option("--out", "-o", help="PNG to write (default: scene_K.png).")] = None,
) -> None:
    """Write a PNG of a scene with its instance masks, outlines and labels drawn over it."""
    from shopvrb2.io.dataset import get_scene
    from shopvrb2.visualize import draw_scene, write_png

    record = get_scene(root, scene)
    out = out or Path(f"scene_{scene}.png")
    write_png(out, draw_scene(record))
    console.print(f"{record.scene_id}: {len(record.objects)} objects → {out}")
    if record.instruction:
        truth = "ground truth withheld (private/)" if record.ground_truth_withheld else (
            f"answer {record.answer} g" if record.answer else f"goal {record.goal} {record.target}")
        console.print(f"[{record.family}] {record.instruction}  →  {truth}", highlight=False, markup=False)
        if record.program:
            console.print("program: " + " → ".join(str(n) for n in record.program), highlight=False, markup=False)


@app.command()
def export(
    root: DirArg,
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for <split>_scenes.json and images/.")],
    split: Annotated[str, typer.Option(help="Split to export.")] = "train",
) -> None:
    """Export a split as MuBlE / SHOP-VRB2 scene JSON (with the PNGs), for tools built on the original code."""
    from shopvrb2.io.convert import export_muble

    console.print(f"wrote {export_muble(root, split, out)}")


@app.command("import")
def import_(
    source: Annotated[Path, typer.Argument(help="MuBlE scene JSON: a combined file, one scene file, or a folder of them.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="New dataset folder to create.")],
    dataset: DatasetOpt = "shop-vrb2",
) -> None:
    """Import MuBlE / SHOP-VRB2 scene JSON into a shopvrb2 dataset folder (Parquet shards + manifest)."""
    from shopvrb2.io.convert import import_muble

    manifest = import_muble(source, out, dataset=dataset)
    console.print(f"imported {sum(manifest.counts.values())} scenes → {out} (" +
                  ", ".join(f"{k} {v}" for k, v in manifest.counts.items()) + ")")


@app.command()
def doctor(frame: Annotated[Path | None, typer.Option(help="Also write the test frame to this PNG.")] = None) -> None:
    """Report versions and the GL backend, and render a test frame; prints a fix for anything missing."""
    from shopvrb2.doctor import render_check, version_checks

    checks = version_checks() + render_check(str(frame) if frame else None)
    table = Table(show_header=True)
    for column in ("check", "", "detail", "fix"):
        table.add_column(column)
    for c in checks:
        table.add_row(c.name, "[green]ok[/green]" if c.ok else "[red]FAIL[/red]", c.detail, "" if c.ok else c.fix)
    console.print(table)
    if not all(c.ok for c in checks):
        raise typer.Exit(1)


EVALUATE_EXAMPLES = """
[bold]Examples[/bold]

  shopvrb2 evaluate my_agent                         # ./my_agent.py on the test split, state track
  shopvrb2 evaluate oracle --data demo --split val   # a registered agent (oracle, random) on another split
  shopvrb2 evaluate agents/clier.py:Clier --track vision --workers 4
  shopvrb2 evaluate my_pkg.agent --executor ray --address auto
  shopvrb2 evaluate tcp://gpu-box:5555               # an agent served elsewhere with 'shopvrb2 serve'
  shopvrb2 evaluate my_agent --disturb               # the robustness track

Rerun the same command after an interruption: finished episodes are kept and the run resumes.
"""

DataOpt = Annotated[Path, typer.Option("--data", help="Dataset folder written by 'shopvrb2 generate'.")]
WorkersOpt = Annotated[int | None, typer.Option("--workers", "-w", help="Parallel workers (0 = inline; default: CPU count). Does not change the results.")]
ExecutorOpt = Annotated[str, typer.Option(help="Where episodes run: local (process pool) or ray.")]
AddressOpt = Annotated[str | None, typer.Option(help="Ray cluster address (with --executor ray; default: start a local one).")]


@app.command(epilog=EVALUATE_EXAMPLES)
def evaluate(
    agent: Annotated[str, typer.Argument(help="my_agent (./my_agent.py), a file path, a dotted module[:Class], a registered name (oracle, random), or tcp://host:port.")],
    data: DataOpt = Path("shopvrb2-data/shop-vrb2"),
    split: Annotated[str, typer.Option(help="Split to evaluate on.")] = "test",
    track: Annotated[str, typer.Option(help="state (scene graph, targets by index) or vision (RGB-D, targets by estimate).")] = "state",
    out: Annotated[Path | None, typer.Option("--out", "-o", help="Results folder (default: ./results/AGENT-SPLIT-TRACK).")] = None,
    episodes: Annotated[int | None, typer.Option("--episodes", "-n", help="Only the first N episodes of the split.")] = None,
    seed: Annotated[int, typer.Option(help="Evaluation seed (sensor noise, disturbances).")] = 0,
    max_primitives: Annotated[int, typer.Option(help="Primitive budget per episode.")] = 60,
    disturb: Annotated[bool, typer.Option(help="Robustness track: one seeded disturbance per episode (push, drop, scale bias).")] = False,
    record: Annotated[bool, typer.Option(help="Write a GIF of every rollout to OUT/videos/.")] = False,
    inline: Annotated[bool, typer.Option(help="Call the agent in the simulator's process (no time limit; for debugging).")] = False,
    call_timeout: Annotated[float, typer.Option(help="Seconds an agent may take per act() call.")] = 10.0,
    workers: WorkersOpt = None,
    executor: ExecutorOpt = "local",
    address: AddressOpt = None,
    agent_version: Annotated[str, typer.Option(help="Recorded in the submission metadata.")] = "",
    commit: Annotated[str, typer.Option(help="The agent's code commit, recorded in the submission metadata.")] = "",
) -> None:
    """Run an agent closed-loop on a split; print the success and failure-type tables; write a submission."""
    from shopvrb2.evaluator.evaluate import EvaluationConfig, write_reports
    from shopvrb2.evaluator.evaluate import evaluate as run
    from shopvrb2.evaluator.report import print_tables

    config = EvaluationConfig(agent=agent, root=str(data), split=split, track=track, seed=seed,
                              max_primitives=max_primitives, disturb=disturb, isolation="inline" if inline else "process",
                              call_timeout=call_timeout, episodes=episodes, record=record, agent_version=agent_version,
                              commit=commit)
    name = Path(agent.partition(":")[0]).stem.replace("/", "_") or "agent"
    out = out or Path("results") / f"{name}-{split}-{track}{'-disturb' if disturb else ''}"
    n_workers = _workers(workers)
    progress = _progress("episodes")
    bar = progress.add_task(f"evaluating {agent}", total=None)

    def on_start(todo: int, done: int) -> None:  # the bar appears only once the inputs are checked
        progress.update(bar, total=todo, completed=done)
        progress.start()

    try:
        result = run(config, out, workers=n_workers, executor=executor, address=address, on_start=on_start,
                     on_chunk=lambda c: progress.advance(bar, len(c.results)))
    finally:
        if progress.live.is_started:
            progress.stop()
    summary = write_reports(result, n_workers, executor)
    console.print(f"[bold]{agent}[/bold] on {split} ({track} track): {len(result.results)} episodes, "
                  f"{result.made} run in {result.seconds:.1f} s, {result.skipped} resumed")
    print_tables(summary, console)
    console.print(f"results → {out}/ (results.parquet, actions.parquet, summary.json, report.html)")


@app.command()
def serve(
    agent: Annotated[str, typer.Argument(help="The agent to host (as for 'evaluate').")],
    port: Annotated[int, typer.Option(help="TCP port to listen on.")] = 5555,
    host: Annotated[str, typer.Option(help="Interface to bind (* = all).")] = "*",
) -> None:
    """Host an agent over ZMQ, so 'shopvrb2 evaluate tcp://HOST:PORT' can run it from another process or machine."""
    from shopvrb2.evaluator.loading import load_agent_factory
    from shopvrb2.evaluator.remote import serve as run

    load_agent_factory(agent)
    err_console.print(f"serving {agent} on tcp://{host}:{port} (Ctrl-C to stop)")
    run(agent, f"tcp://{host}:{port}")


@app.command()
def verify(
    submission: Annotated[Path, typer.Argument(help="A results folder written by 'shopvrb2 evaluate'.")],
    data: DataOpt = Path("shopvrb2-data/shop-vrb2"),
    workers: WorkersOpt = None,
    executor: ExecutorOpt = "local",
    address: AddressOpt = None,
) -> None:
    """Validate a submission and replay its action logs in the simulator; reject any episode whose claim differs.

    Exit code 0: every episode reproduced; 1: some were rejected (listed); 2: the submission is malformed.
    """
    from shopvrb2.evaluator.verify import verify as run

    report = run(submission, data, workers=_workers(workers), executor=executor, address=address)
    if report.ok:
        console.print(f"[green]verified[/green]: all {report.episodes} episodes reproduced by replay → {submission}/verification.json")
        return
    table = Table(title=f"{len(report.rejected)} of {report.episodes} episodes rejected")
    table.add_column("scene")
    table.add_column("reason")
    for r in report.rejected:
        table.add_row(r.scene_id, r.reason)
    console.print(table)
    raise typer.Exit(1)


@app.command()
def leaderboard(
    submissions: Annotated[list[Path], typer.Argument(help="Submission folders (verified ones are marked).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the static site (index.html).")] = Path("site"),
) -> None:
    """Render a static HTML leaderboard ranked by overall success, with per-family columns and failure types."""
    from shopvrb2.evaluator.leaderboard import load_entry, render_leaderboard

    entries = [load_entry(s) for s in submissions]
    page = render_leaderboard(entries, out)
    console.print(f"{len(entries)} submissions ({sum(e.verified for e in entries)} verified) → {page}")


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, ValidationError):
        err = exc.errors()[0]
        field = ".".join(str(p) for p in err["loc"]) or exc.title
        return f"invalid setting {field}: {err['msg']} (got {err.get('input')!r})"
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def main() -> None:
    """Console entry point: runs the app and turns known errors into one line and exit code 2."""
    try:
        code = app(standalone_mode=False)
        if isinstance(code, int) and code:
            sys.exit(code)
    except (ShopVRB2Error, ValidationError) as exc:
        if os.environ.get("SHOPVRB2_DEBUG"):
            raise
        err_console.print(f"[red]error:[/red] {_one_line(exc)}", highlight=False, soft_wrap=True)
        sys.exit(2)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except typer.Abort:
        err_console.print("aborted")
        sys.exit(130)
    except Exception as exc:  # usage errors (bad option values) arrive here with standalone_mode=False
        if hasattr(exc, "format_message") and hasattr(exc, "exit_code"):  # click's ClickException, vendored by typer
            err_console.print(f"[red]error:[/red] {exc.format_message()}", highlight=False, soft_wrap=True)
            sys.exit(exc.exit_code)
        raise


if __name__ == "__main__":
    main()
