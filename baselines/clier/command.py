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
  shopvrb2 evaluate clier --checkpoint clier-ckpt                          # evaluate the retrained one

Rerun the same command after an interruption: training resumes where it stopped, to the same weights.
"""
EPOCHS = {"program": 12, "planner": 30, "segmentation": 8, "attributes": 10}
BATCH = {"program": 128, "planner": 256, "segmentation": 8, "attributes": 64}


@train_app.command("clier", epilog=TRAIN_EXAMPLES)
def clier(
    data: Annotated[Path, typer.Option(help="Dataset folder written by 'shopvrb2 generate' (train and val splits with demonstrations).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Checkpoint folder: OUT/program/ and OUT/planner/ (model.safetensors + card.json).")],
    module: Annotated[str, typer.Option(help="program, planner, segmentation, attributes or all (program and planner; "
                                        "the perception modules train on their own).")] = "all",
    seed: Annotated[int, typer.Option(help="Training seed (initial weights, batch order).")] = 0,
    epochs: Annotated[int | None, typer.Option(help="Epochs (default: 12 program, 30 planner, 8 segmentation, 10 attributes).")] = None,
    threads: Annotated[int, typer.Option(help="torch CPU threads.")] = 1,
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
    command = shlex.join(["shopvrb2", *sys.argv[1:]])
    for name in modules:
        settings = TrainSettings(module=name, data=str(data), fingerprint=fingerprint(data), seed=seed,
                                 epochs=epochs or EPOCHS[name], batch_size=BATCH[name], threads=threads)
        with _progress("steps") as progress:
            bar = progress.add_task(f"training clier {name}", total=None)
            card = train_module(settings, out, command,
                                on_step=lambda done, total, bar=bar: progress.update(bar, completed=done, total=total))
        metrics = ", ".join(f"{k} {v:.4f}" for k, v in card["val_metrics"].items())
        console.print(f"clier {name}: {card['parameters']} parameters, {card['training_seconds']:.0f} s, "
                      f"epoch {card['selected_epoch']} kept ({metrics}) → {out / name}/")


def configure_evaluation(checkpoint: Path | None, gt: str) -> tuple[str, tuple[str, ...]]:
    """Check ``--checkpoint`` / ``--gt`` of ``shopvrb2 evaluate clier`` up front (a bad checkpoint is one
    line, before any episode runs), hand the checkpoint to the agent processes through the environment, and
    return the note recorded in the submission's ``agent_version`` (which weights) and the grants that
    ``--gt`` opens (the ground truth reaches the agent only through them)."""
    import hashlib
    import os

    from shopvrb2.baselines.clier.agent import CHECKPOINT_ENV, GRANT_OF, parse_gt
    from shopvrb2.baselines.clier.checkpoint import SHIPPED, WEIGHTS, load_module

    parts = parse_gt(gt)
    folder = (checkpoint or SHIPPED).resolve()
    digest = hashlib.sha256()
    learned = [m for m in ("program", "planner") if m not in parts]
    if not {"pose", "attributes"} <= set(parts):  # the vision track's perception (skipped when both are granted)
        learned += [m for m in ("segmentation", "attributes") if (folder / m / WEIGHTS).is_file()]
    for module in learned:
        load_module(folder / module, module)
        digest.update((folder / module / WEIGHTS).read_bytes())
    os.environ[CHECKPOINT_ENV] = str(folder)
    return (f"weights={digest.hexdigest()[:12]}" if learned else ""), tuple(GRANT_OF[p] for p in parts)
