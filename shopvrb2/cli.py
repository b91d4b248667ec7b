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
  shopvrb2 generate --dataset ycb-vrb --train-scenes 330   # the same 30 test scenes + 300 train / 30 val
  shopvrb2 generate --scenes 12000 --workers 8 --resolution 848x480
  shopvrb2 generate --scenes 120 --families +stiffness --out stiff   # adds the stiffness families
  shopvrb2 generate --scenes 1200 --levels all --level-episodes 20   # + the level test splits

Rerun the same command after an interruption: finished shards are kept and the job resumes.
"""


def _training_layout(dataset: str, scenes: int | None, split_ratios: str | None, train: int) -> tuple[int, str]:
    """(--scenes, --split-ratios) for ``--train-scenes N``: the default test split plus N train/val scenes."""
    from shopvrb2.errors import InvalidInputError
    from shopvrb2.generators.config import DEFAULT_SCENES, DEFAULT_SPLIT_RATIOS

    if DEFAULT_SPLIT_RATIOS[dataset][:2] != (0.0, 0.0):
        raise InvalidInputError(f"--train-scenes is for datasets whose default is a test split only (ycb-vrb); "
                                f"{dataset} has train/val splits: use --scenes and --split-ratios")
    if train < 2 or scenes is not None or split_ratios is not None:
        raise InvalidInputError("--train-scenes N (N >= 2) sets the layout itself: leave out --scenes and --split-ratios")
    val = max(1, round(train / 11))
    test = DEFAULT_SCENES[dataset]
    return test + train, f"{train - val}:{val}:{test}"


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
    secret: Annotated[Path | None, typer.Option(help="The organiser's secret file: the private (test) split becomes a challenge split drawn from it, with no public rows. Without it the test split is reproducible from the public seed.")] = None,
    weights: Annotated[str, typer.Option("--weights", help="Hidden-property profile: default (contents, wall and density variation, soft/firm variants; tasks balanced against appearance) or muble (the original SHOP-VRB2 rule, for comparison with the paper).")] = "default",
    levels: Annotated[str, typer.Option("--levels", help="Generalisation levels to add as private test splits: all, or a comma list of names or numbers (docs/levels.md). Held-out combinations are then kept out of train, val and test.")] = "",
    level_episodes: Annotated[int, typer.Option("--level-episodes", help="Episodes per family of each level split.")] = 100,
    train_scenes: Annotated[int, typer.Option("--train-scenes", help="ycb-vrb: also make N training scenes (train:val 10:1), numbered after the fixed test split, which stays the default job's scenes.")] = 0,
) -> None:
    """Generate scenes (sample, place, settle in MuJoCo, render RGB-D + masks) into Parquet splits."""
    from shopvrb2.catalog import OBJECT_SETS
    from shopvrb2.generators.config import DEFAULT_SCENES, DEFAULT_SPLIT_RATIOS, GenerateConfig, SceneSettings
    from shopvrb2.generators.pipeline import generate as run
    from shopvrb2.generators.secret import read_secret, secret_id

    OBJECT_SETS.get(dataset)
    width, height = _parse_resolution(resolution)
    if train_scenes:
        scenes, split_ratios = _training_layout(dataset, scenes, split_ratios, train_scenes)
    secret_bytes = read_secret(secret) if secret is not None else None
    config = GenerateConfig(
        secret_id=secret_id(secret_bytes) if secret_bytes else "",
        dataset=dataset, scenes=DEFAULT_SCENES.get(dataset, 1) if scenes is None else scenes, seed=seed,
        split_ratios=_parse_ratios(split_ratios) if split_ratios else DEFAULT_SPLIT_RATIOS.get(dataset, (10.0, 1.0, 1.0)),
        shard_size=shard_size, families=families, sequences=sequences,
        scene=SceneSettings(width=width, height=height, weight_profile=_weight_profile(weights)),
        keyframe_format=keyframe_format, levels=tuple(p for p in levels.split(",") if p.strip()),
        level_episodes=level_episodes, test_first=bool(train_scenes),
    )
    n_workers = _workers(workers)
    out = out or Path("shopvrb2-data") / dataset
    with _progress("scenes") as progress:
        bar = progress.add_task(f"generating {dataset}", total=None)

        def on_start(todo: int, done: int) -> None:
            progress.update(bar, total=todo + done, completed=done)

        summary = run(config, out, workers=n_workers, executor=executor, secret=secret_bytes,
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
    kinds = stats["split_kinds"]
    console.print("splits: " + ", ".join(f"{k} {v}" + (f" ({kinds[k]})" if kinds[k] != "public" else "")
                                         for k, v in stats["splits"].items()))
    for level in stats["levels"]:
        console.print(f"level {level['number']} [bold]{level['name']}[/bold] ({level['title']}): {level['held_out']}",
                      highlight=False)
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
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for MuBlE's layout: <split>_scenes.json, scenes/, "
                                      "<split>_instructions.json, images/, sequences/.")],
    split: Annotated[str, typer.Option(help="Split to export.")] = "train",
    format_: Annotated[str, typer.Option("--format", help="Output format (muble: MuBlE / SHOP-VRB2 JSON).")] = "muble",
    include_private: Annotated[bool, typer.Option("--include-private", help="Export a private split too (its "
                                                  "programs, weights and sequences are the answers).")] = False,
) -> None:
    """Export a split in MuBlE's layout (scenes, instructions, sequence.json), readable by MuBlE's own code."""
    from shopvrb2.errors import InvalidInputError
    from shopvrb2.io.convert import export_muble

    if format_ != "muble":
        raise InvalidInputError(f"--format {format_!r}: the only export format is muble")
    report = export_muble(root, split, out, include_private=include_private)
    console.print(f"wrote {len(report.files) - 2} scenes, their instructions and {report.sequences} sequences "
                  f"→ {out}", highlight=False, soft_wrap=True)
    for line in report.unexpressed:
        console.print(f"not expressible in MuBlE's format: {line}", highlight=False, markup=False, soft_wrap=True)


@app.command("import")
def import_(
    source: Annotated[Path, typer.Argument(help="MuBlE JSON: a dataset folder, a combined *_scenes.json, a folder of "
                                           "per-scene files, or an instruction file beside its scenes.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="New dataset folder to create.")],
    dataset: DatasetOpt = "shop-vrb2",
    instructions: Annotated[Path | None, typer.Option(help="MuBlE instruction file (default: the one beside "
                                                      "the scenes).")] = None,
    sequences: Annotated[Path | None, typer.Option(help="MuBlE sequence.json, or a folder of <scene>/sequence.json, "
                                                   "to import as demonstrations (default: the dataset folder's "
                                                   "sequences/).")] = None,
) -> None:
    """Import MuBlE / SHOP-VRB2 JSON into a shopvrb2 dataset folder: every instruction becomes an episode."""
    from shopvrb2.io.convert import import_muble

    manifest, notes = import_muble(source, out, dataset=dataset, instructions=instructions, sequences=sequences)
    console.print(f"imported {sum(manifest.counts.values())} episodes → {out} (" +
                  ", ".join(f"{k} {v}" for k, v in manifest.counts.items()) + ")", highlight=False, soft_wrap=True)
    for line in notes:
        console.print(line, highlight=False, markup=False, soft_wrap=True)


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
    grant: Annotated[str, typer.Option("--grant", help="Open ground-truth grants to the agent: a comma list of program, poses, attributes, hidden, planner. Runs with grants are never ranked.")] = "",
    family: Annotated[list[str] | None, typer.Option("--family", help="Only this task family (repeatable): a partial run, verifiable but never ranked.")] = None,
    scene: Annotated[list[int] | None, typer.Option("--scene", help="Only this scene index (repeatable): a partial run, verifiable but never ranked.")] = None,
    name: Annotated[str, typer.Option("--name", help="The entry's name on the leaderboard (default: the agent).")] = "",
    sandbox: Annotated[bool, typer.Option(help="Confine the agent's process with Landlock so it cannot read the dataset or the results (where the kernel allows).")] = True,
    sign_key: Annotated[Path | None, typer.Option(help="The organiser's Ed25519 private key ('shopvrb2 keygen'): sign the results.")] = None,
    checkpoint: Annotated[Path | None, typer.Option(help="clier only: a checkpoint folder from 'shopvrb2 train clier' (default: the shipped one).")] = None,
    gt: Annotated[str, typer.Option(help="clier only: ablations with ground truth, a comma list of program, planner, pose, attributes (pose and attributes: vision track); opens those grants (unranked).")] = "",
) -> None:
    """Run an agent closed-loop on a split; print the success and failure-type tables; write a submission."""
    if (checkpoint or gt) and agent != "clier":
        from shopvrb2.errors import InvalidInputError

        raise InvalidInputError(f"--checkpoint and --gt are options of the clier agent, not of {agent!r}")
    if agent == "prior":
        from shopvrb2.baselines.prior import prepare_model

        prepare_model(data)  # fitted here, on the public train split: the agent's sandbox hides the dataset
    if agent == "clier":
        from shopvrb2.baselines.clier.command import configure_evaluation

        dataset = None
        if track == "vision" and (data / "manifest.json").is_file():  # whose perception heads the agent loads
            from shopvrb2.io.manifest import read_manifest

            dataset = read_manifest(data).dataset
        note, gt_grants = configure_evaluation(checkpoint, gt, dataset)
        agent_version = " ".join(filter(None, [agent_version, note]))
        grant = ",".join(filter(None, [grant, *gt_grants]))
    from shopvrb2.evaluator.evaluate import EvaluationConfig, write_reports
    from shopvrb2.evaluator.evaluate import evaluate as run
    from shopvrb2.evaluator.report import print_tables

    config = EvaluationConfig(agent=agent, root=str(data), split=split, track=track, seed=seed,
                              max_primitives=max_primitives, disturb=disturb, isolation="inline" if inline else "process",
                              call_timeout=call_timeout, episodes=episodes, record=record, agent_version=agent_version,
                              commit=commit, grants=tuple(g for g in grant.split(",") if g), families=tuple(family or ()),
                              scenes=tuple(scene or ()), name=name, sandbox=sandbox,
                              sign_key=str(sign_key) if sign_key else "")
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
    from shopvrb2.evaluator.failures import print_failures

    if print_failures(result.results, out / "actions.parquet", console):
        raise typer.Exit(1)


@app.command()
def serve(
    agent: Annotated[str, typer.Argument(help="The agent to host (as for 'evaluate').")],
    port: Annotated[int, typer.Option(help="TCP port to listen on.")] = 5555,
    host: Annotated[str, typer.Option(help="Interface to bind (* = all).")] = "*",
    scores: Annotated[Path | None, typer.Option(help="Write the per-family scores a hosted evaluation sends at its end to this JSON file.")] = None,
) -> None:
    """Host an agent over ZMQ, so 'shopvrb2 evaluate tcp://HOST:PORT' can run it from another process or machine."""
    from shopvrb2.evaluator.loading import load_agent_factory
    from shopvrb2.evaluator.remote import serve as run
    from shopvrb2.io.layout import atomic_write_text

    def on_scores(payload: dict) -> None:
        overall = payload.get("overall", {})
        err_console.print(f"hosted evaluation finished: {overall.get('successes')}/{overall.get('n')} successes; "
                          + ", ".join(f"{k} {v['successes']}/{v['n']}" for k, v in payload.get("families", {}).items()))
        if scores is not None:
            atomic_write_text(scores, json.dumps(payload, indent=2, sort_keys=True) + "\n")

    load_agent_factory(agent)
    err_console.print(f"serving {agent} on tcp://{host}:{port} (Ctrl-C to stop)")
    run(agent, f"tcp://{host}:{port}", on_scores=on_scores)


@app.command()
def keygen(
    out: Annotated[Path, typer.Option("--out", "-o", help="Key file prefix: writes PREFIX.key (private, keep it) and PREFIX.pub.")] = Path("organiser"),
) -> None:
    """Make the organiser's Ed25519 key pair: evaluate/verify --sign-key PREFIX.key, leaderboard --public-key PREFIX.pub."""
    from shopvrb2.evaluator.signing import keygen as make

    private, public = make(out)
    console.print(f"private key → {private} (keep it secret)   public key → {public} (give it to the leaderboard)")


@app.command()
def verify(
    submission: Annotated[Path, typer.Argument(help="A results folder written by 'shopvrb2 evaluate'.")],
    data: DataOpt = Path("shopvrb2-data/shop-vrb2"),
    workers: WorkersOpt = None,
    executor: ExecutorOpt = "local",
    address: AddressOpt = None,
    sign_key: Annotated[Path | None, typer.Option(help="The organiser's Ed25519 private key: sign a reproduced submission (signature.json) for the leaderboard.")] = None,
) -> None:
    """Validate a submission and replay its action logs in the simulator; reject any episode whose claim differs.

    Exit code 0: every episode reproduced; 1: some were rejected (listed); 2: the submission is malformed.
    """
    from shopvrb2.evaluator.verify import verify as run

    report = run(submission, data, workers=_workers(workers), executor=executor, address=address, sign_key=sign_key)
    for note in report.notes + [f"off protocol (never ranked): {d}" for d in report.off_protocol]:
        console.print(f"[yellow]note[/yellow]: {note}", highlight=False)
    if report.ok:
        signed = f" and {submission}/signature.json (signed)" if sign_key else ""
        console.print(f"[green]verified[/green]: all {report.episodes} episodes reproduced by replay → {submission}/verification.json{signed}")
        return
    table = Table(title=f"{len(report.rejected)} of {report.episodes} episodes rejected")
    table.add_column("scene")
    table.add_column("reason")
    for r in report.rejected:
        table.add_row(r.scene_id, r.reason)
    console.print(table)
    raise typer.Exit(1)


REPLAY_EXAMPLES = """
[bold]Examples[/bold]

  shopvrb2 replay results/my_agent-test-state --scene shop-vrb2_test_000004 --out clip.mp4
  shopvrb2 replay results/my_agent-test-state --scene shop-vrb2_test_000004 --out clip.gif --keyframes

The failure table of 'shopvrb2 evaluate' names an example scene for each reason: replay it to watch it.
"""


@app.command(epilog=REPLAY_EXAMPLES)
def replay(
    results: Annotated[Path, typer.Argument(help="A results folder written by 'shopvrb2 evaluate'.")],
    scene: Annotated[str, typer.Option("--scene", help="The episode's scene id, e.g. shop-vrb2_test_000004.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="The clip to write: .mp4 (needs shopvrb2[video]) or .gif.")],
    data: DataOpt = Path("shopvrb2-data/shop-vrb2"),
    keyframes: Annotated[bool, typer.Option(help="One frame per keyframe instead of one per 20 Hz control step.")] = False,
    fps: Annotated[float | None, typer.Option(help="Frames per second of the clip (default: real time; keyframes 0.6 s each).")] = None,
) -> None:
    """Replay one episode of a submission in the simulator and write it as a video clip."""
    from shopvrb2.evaluator.replay import replay as run

    with _progress("frames") as progress:
        bar = progress.add_task(f"replaying {scene}", total=None)
        clip = run(results, data, scene, out, keyframes=keyframes, fps=fps, on_frame=lambda: progress.advance(bar))
    same = "as recorded" if clip.reproduced else f"[red]recorded {clip.recorded.code}: the replay differs[/red]"
    console.print(f"{clip.scene_id}: {clip.replayed.code} ({same}), {clip.frames} frames → {clip.path}")


@app.command()
def leaderboard(
    submissions: Annotated[list[Path], typer.Argument(help="Submission folders (verified ones are marked).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the static site (index.html).")] = Path("site"),
    public_key: Annotated[Path | None, typer.Option(help="The organiser's Ed25519 public key (PREFIX.pub from 'shopvrb2 keygen'): only what it signed is verified.")] = None,
    fingerprint: Annotated[str | None, typer.Option(help="The official dataset's fingerprint (sha256 of its manifest.json): runs on any other dataset are not verified.")] = None,
) -> None:
    """Render a static HTML leaderboard ranked by overall success, with per-family columns and failure types."""
    from shopvrb2.evaluator.leaderboard import load_entry, render_leaderboard
    from shopvrb2.evaluator.signing import load_public_key

    key = load_public_key(public_key) if public_key is not None else None
    entries = [load_entry(s, public_key=key, fingerprint=fingerprint) for s in submissions]
    page = render_leaderboard(entries, out)
    console.print(f"{len(entries)} submissions ({sum(e.verified for e in entries)} verified, "
                  f"{sum(e.ranked for e in entries)} ranked) → {page}")


def _add_train_commands() -> None:
    from shopvrb2.baselines.clier.command import TABLES_EXAMPLES, tables, train_app

    app.add_typer(train_app, name="train")
    app.command("tables", epilog=TABLES_EXAMPLES)(tables)


_add_train_commands()


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, ValidationError):
        err = exc.errors()[0]
        field = ".".join(str(p) for p in err["loc"]) or exc.title
        return f"invalid setting {field}: {err['msg']} (got {err.get('input')!r})"
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def _exit_now(code: int) -> None:
    """Exit with ``code`` once the error line is out, skipping the interpreter's teardown: a native library's
    worker thread still alive at teardown aborted the process now and then ("terminate called without an
    active exception", exit -6 instead of 2). Nothing is left to write: every output is written atomically."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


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
        _exit_now(2)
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
