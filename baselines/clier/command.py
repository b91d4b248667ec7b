"""``shopvrb2 train clier``: train CLIER's program generator and action planner from a dataset folder."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import Annotated

import typer

train_app = typer.Typer(help="Train the reference baselines' learned modules.", no_args_is_help=True)

TRAIN_EXAMPLES = """
[bold]Examples[/bold]

  shopvrb2 train clier --data shopvrb2-data/shop-vrb2 --out clier-ckpt     # both modules
  shopvrb2 train clier --data DIR --out clier-ckpt --module planner --seed 1
  shopvrb2 train clier --data SHOP --data YCB --out clier-ckpt             # both datasets
  shopvrb2 train clier --data DIR --out ck --module segmentation
  shopvrb2 train clier --data DIR --out ck --module attributes --proposals ck/segmentation
  shopvrb2 evaluate clier --checkpoint clier-ckpt                          # evaluate the retrained one

Rerun the same command after an interruption: training resumes where it stopped, to the same weights.
"""
EPOCHS = {"program": 16, "planner": 30, "segmentation": 8, "attributes": 10}
BATCH = {"program": 128, "planner": 256, "segmentation": 8, "attributes": 64}


@train_app.command("clier", epilog=TRAIN_EXAMPLES)
def clier(
    data: Annotated[list[Path], typer.Option(metavar="DIR", help="Dataset folder written by 'shopvrb2 generate' (train and val splits with "
                                             "demonstrations); repeat it to train program and planner on several "
                                             "(e.g. SHOP-VRB2 and 'generate --dataset ycb-vrb --train-scenes N').")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Checkpoint folder: OUT/program/ and OUT/planner/ (model.safetensors + card.json).")],
    module: Annotated[str, typer.Option(help="program, planner, segmentation, attributes or all (program and planner; "
                                        "the perception modules train on their own).")] = "all",
    seed: Annotated[int, typer.Option(help="Training seed (initial weights, batch order).")] = 0,
    epochs: Annotated[int | None, typer.Option(help="Epochs (default: 16 program, 30 planner, 8 segmentation, 10 attributes).")] = None,
    threads: Annotated[int, typer.Option(help="torch CPU threads.")] = 1,
    schedule: Annotated[str, typer.Option(help="Learning rate over the run: constant, or cosine (falls to 0 at the "
                                          "last step).")] = "constant",
    proposals: Annotated[Path | None, typer.Option(metavar="SEG_DIR", help="attributes: also train on the masks of this "
                                                   "segmentation head (e.g. OUT/segmentation) that match a ground-truth "
                                                   "mask, the masks the attribute head is given at run time.")] = None,
) -> None:
    """Train CLIER's learned modules on the train split, keep the best epoch on val, write checkpoints."""
    from shopvrb2.baselines.clier.data import fingerprint
    from shopvrb2.baselines.clier.train import TrainSettings, train_module
    from shopvrb2.cli import _progress, console
    from shopvrb2.errors import InvalidInputError

    modules = ("program", "planner") if module == "all" else (module,)
    if any(m not in EPOCHS for m in modules):
        raise InvalidInputError(f"--module {module!r}: use program, planner, segmentation, attributes or all")
    if epochs is not None and epochs < 1 or threads < 1:
        raise InvalidInputError("--epochs and --threads must be >= 1")
    if schedule not in ("constant", "cosine"):
        raise InvalidInputError(f"--schedule {schedule!r}: use constant or cosine")
    if len(data) > 1 and set(modules) - {"program", "planner"}:
        raise InvalidInputError("--data given more than once: only the program and planner modules train on several datasets")
    if proposals is not None:
        from shopvrb2.baselines.clier.checkpoint import load_module

        if modules != ("attributes",):
            raise InvalidInputError("--proposals: only the attributes module trains on a segmentation head's masks")
        load_module(proposals, "segmentation")  # a bad folder is one line, before the data is read
    first, *extra = data
    command = shlex.join(["shopvrb2", *sys.argv[1:]])
    for name in modules:
        settings = TrainSettings(module=name, data=str(first), fingerprint=fingerprint(first),
                                 extra_data=tuple(map(str, extra)), extra_fingerprints=tuple(map(fingerprint, extra)),
                                 seed=seed, epochs=epochs or EPOCHS[name], batch_size=BATCH[name], threads=threads,
                                 schedule=schedule, proposals=str(proposals.resolve()) if proposals else "")
        with _progress("steps") as progress:
            bar = progress.add_task(f"training clier {name}", total=None)
            card = train_module(settings, out, command,
                                on_step=lambda done, total, bar=bar: progress.update(bar, completed=done, total=total))
        metrics = ", ".join(f"{k} {v:.4f}" for k, v in card["val_metrics"].items())
        console.print(f"clier {name}: {card['parameters']} parameters, {card['training_seconds']:.0f} s, "
                      f"epoch {card['selected_epoch']} kept ({metrics}) → {out / name}/")


def configure_evaluation(checkpoint: Path | None, gt: str, dataset: str | None = None) -> tuple[str, tuple[str, ...]]:
    """Check ``--checkpoint`` / ``--gt`` of ``shopvrb2 evaluate clier`` up front (a bad checkpoint is one
    line, before any episode runs), hand the checkpoint to the agent processes through the environment, and
    return the note recorded in the submission's ``agent_version`` (which weights) and the grants that
    ``--gt`` opens (the ground truth reaches the agent only through them). ``dataset``: the vision track's
    dataset, whose perception heads (``CHECKPOINT/DATASET/`` where present) are checked and digested; None
    (the state track) digests the default perception folders."""
    import hashlib
    import os

    from shopvrb2.baselines.clier.agent import CHECKPOINT_ENV, GRANT_OF, parse_gt
    from shopvrb2.baselines.clier.checkpoint import (
        PERCEPTION,
        SHIPPED,
        WEIGHTS,
        check_perception_dataset,
        load_module,
        perception_folder,
    )

    parts = parse_gt(gt)
    folder = (checkpoint or SHIPPED).resolve()
    digest = hashlib.sha256()
    learned = [(m, folder / m) for m in ("program", "planner") if m not in parts]
    if not {"pose", "attributes"} <= set(parts):  # the vision track's perception (skipped when both are granted)
        where = {m: perception_folder(folder, dataset, m) if dataset else folder / m for m in PERCEPTION}
        learned += [(m, where[m]) for m in PERCEPTION if dataset or (where[m] / WEIGHTS).is_file()]
    for module, path in learned:
        _, card = load_module(path, module)
        if module == "attributes" and dataset and "attributes" not in parts:
            check_perception_dataset(path, card, dataset)
        digest.update((path / WEIGHTS).read_bytes())
    os.environ[CHECKPOINT_ENV] = str(folder)
    return (f"weights={digest.hexdigest()[:12]}" if learned else ""), tuple(GRANT_OF[p] for p in parts)


TABLES_EXAMPLES = """
[bold]Examples[/bold]

  shopvrb2 tables --shop-vrb2 DATA --ycb-vrb YCB --out tables            # every row
  shopvrb2 tables --shop-vrb2 DATA --rows shop-state,shop-state-gt-program --episodes 20 --out t
  shopvrb2 tables --list                                                  # the rows

Writes OUT/tables.md (ours next to the paper's), OUT/tables.json and one submission folder per row
(OUT/ROW/, accepted by 'shopvrb2 verify OUT/ROW --data DIR'). A row that cannot run is named with the
reason and the command exits 1.
"""


def tables(
    shop_vrb2: Annotated[Path | None, typer.Option("--shop-vrb2", help="SHOP-VRB2 dataset folder (its reproducible test split is evaluated).")] = None,
    ycb_vrb: Annotated[Path | None, typer.Option("--ycb-vrb", help="YCB-VRB dataset folder ('shopvrb2 generate --dataset ycb-vrb').")] = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for tables.md, tables.json and the rows' submissions.")] = Path("tables"),
    rows: Annotated[str, typer.Option(help="Comma list of row ids (default: all; see --list).")] = "",
    episodes: Annotated[int | None, typer.Option("--episodes", "-n", help="Only the first N test episodes per row (a partial, unranked run).")] = None,
    seed: Annotated[int, typer.Option(help="Evaluation seed of every row (one seeded run each, no best-of-N).")] = 0,
    workers: Annotated[int, typer.Option("--workers", "-w", help="Parallel workers per row (0 = inline).")] = 1,
    checkpoint: Annotated[Path | None, typer.Option(help="CLIER checkpoint folder (default: the shipped one).")] = None,
    list_rows: Annotated[bool, typer.Option("--list", help="Print the rows and exit.")] = False,
) -> None:
    """Run the evaluations behind the paper's Tables II and III (and the --disturb row); write them as Markdown and submissions."""
    from shopvrb2.baselines.clier.tables import ROWS, run_tables
    from shopvrb2.cli import console, err_console
    from shopvrb2.errors import InvalidInputError

    if list_rows:
        for row in ROWS:
            console.print(f"{row.id:40s} table {row.table:10s} {row.dataset:9s} {row.track:6s} "
                          f"gt={','.join(row.gt) or '-'}{' --disturb' * row.disturb}", highlight=False, soft_wrap=True)
        return
    known = {r.id: r for r in ROWS}
    wanted = [w.strip() for w in rows.split(",") if w.strip()] or list(known)
    unknown = [w for w in wanted if w not in known]
    if unknown:
        raise InvalidInputError(f"--rows: unknown row {unknown[0]!r} (see 'shopvrb2 tables --list')")
    if episodes is not None and episodes < 1 or workers < 0:
        raise InvalidInputError("--episodes must be >= 1 and --workers >= 0")
    data = {d: p for d, p in (("shop-vrb2", shop_vrb2), ("ycb-vrb", ycb_vrb)) if p is not None}

    def report(outcome) -> None:
        if outcome.error:
            err_console.print(f"[red]row {outcome.row.id} not run[/red]: {outcome.error}", highlight=False, soft_wrap=True)
        else:
            rate = outcome.summary.overall
            console.print(f"row {outcome.row.id}: {rate.successes}/{rate.n} ({100 * rate.rate:.1f} %, 95 % CI "
                          f"{100 * rate.ci_low:.1f}-{100 * rate.ci_high:.1f}) in {outcome.seconds:.0f} s → {outcome.folder}/",
                          highlight=False)

    outcomes = run_tables([known[w] for w in wanted], data, out, episodes=episodes, seed=seed, workers=workers,
                          checkpoint=checkpoint, on_row=report)
    console.print(f"tables → {out / 'tables.md'}")
    if any(o.error for o in outcomes):
        raise typer.Exit(1)
