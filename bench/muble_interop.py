"""Counts for MuBlE interoperability: sources imported, instructions kept, exported files that MuBlE's own code
reads without error, and MuBlE fields lost in a round trip.

    SHOPVRB2_MUBLE_SRC=/path/to/MuBlE python bench/muble_interop.py DATASET --out /tmp/x [--demo tests/data/muble]

DATASET is a generated shopvrb2 dataset (with demonstrations); its train split is exported (and, with
--include-private, its private split too). MuBlE's demo files are imported in every layout and exported back.
"""

from __future__ import annotations

import argparse
import json
import sys
import traceback
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "io"))

from muble_harness import MubleCode, muble_checkout  # noqa: E402

from shopvrb2.io.convert import export_muble, import_muble  # noqa: E402
from shopvrb2.io.muble_source import field_differences  # noqa: E402
from shopvrb2.io.muble_spec import INSTRUCTION_READS, SCENE_READS, SEQUENCE_READS, problems  # noqa: E402


def _try(counter: Counter, kind: str, fn, *args) -> None:
    try:
        result = fn(*args)
        counter[f"{kind} ok"] += 1
        if result is True:
            counter[f"{kind} check passed"] += 1
    except Exception as exc:  # noqa: BLE001  (counting MuBlE's failures is the point)
        counter[f"{kind} error {type(exc).__name__}"] += 1
        if counter[f"{kind} error {type(exc).__name__}"] == 1:
            traceback.print_exc(limit=3)


def judge_export(code: MubleCode | None, folder: Path, split: str) -> Counter:
    counts: Counter = Counter()
    combined = json.loads((folder / f"{split}_scenes.json").read_text())["scenes"]
    singles = {p.stem: json.loads(p.read_text()) for p in sorted((folder / "scenes").glob("*.json"))}
    instructions = json.loads((folder / f"{split}_instructions.json").read_text())["instructions"]
    by_image = {s["image_filename"]: s for s in combined}
    by_pair = {(i["image_filename"], i["instruction"]): i for i in instructions}
    for scene in [*combined, *singles.values()]:
        counts["scene files"] += 1
        counts["scene spec problems"] += len(problems(scene, SCENE_READS))
        if code:
            _try(counts, "scene MuBlE", code.read_scene, scene)
    for ins in instructions:
        counts["instructions"] += 1
        counts["instruction spec problems"] += len(problems(ins, INSTRUCTION_READS))
        if code:
            _try(counts, "instruction MuBlE", code.run_instruction, ins, by_image[ins["image_filename"]],
                 folder / "scenes")
    for path in sorted((folder / "sequences").glob("*/sequence.json")):
        seq = json.loads(path.read_text())
        counts["sequences"] += 1
        counts["sequence steps"] += len(seq["observations"])
        counts["sequence spec problems"] += len(problems(seq, SEQUENCE_READS))
        if code:
            ins = by_pair.get((seq["info"]["image_filename"], seq["info"]["instruction"]))
            _try(counts, "sequence MuBlE", code.replay, seq, ins)
    return counts


def round_trip(demo: Path, out: Path) -> Counter:
    """Import each MuBlE demo layout, export it, compare every MuBlE field of the originals."""
    counts: Counter = Counter()
    layouts = [(demo / "demo/demo_input", None), (demo / "demo/demo_input/NS_AP_demo_scenes.json", None),
               (demo / "demo/demo_input/scenes", None), (demo / "demo/demo_input/NS_AP_demo_instructions.json", None),
               (demo / "demo_output/scene_generaion", None),
               (demo / "demo/demo_input/scenes", demo / "demo_output/instruction_generation/NS_AP_demo_instructions.json")]
    for k, (source, instructions) in enumerate(layouts):
        dataset = out / f"import-{k}"
        manifest, _ = import_muble(source, dataset, instructions=instructions)
        counts["sources imported"] += 1
        split = next(iter(manifest.counts))
        exported = out / f"export-{k}"
        export_muble(dataset, split, exported)
        ins_file = instructions or next(iter(sorted(
            (source if source.is_dir() else source.parent).glob("*instructions*.json"))), None)
        if ins_file is None and source.is_dir() and (source.parent / "NS_AP_demo_instructions.json").exists():
            ins_file = source.parent / "NS_AP_demo_instructions.json"
        if ins_file:
            original = json.loads(ins_file.read_text())["instructions"]
            back = json.loads((exported / f"{split}_instructions.json").read_text())["instructions"]
            counts["instructions in"] += len(original)
            counts["instructions kept"] += len(back)
            pairs = {(i["image_filename"], i["instruction"]): i for i in back}
            for item in original:
                lost = field_differences(item, pairs.get((item["image_filename"], item["instruction"]), {}))
                counts["instruction fields lost"] += len(lost)
        scene_src = source if source.is_file() and "scenes" in source.name else None
        originals = ([*json.loads(scene_src.read_text())["scenes"]] if scene_src else
                     [json.loads(p.read_text()) for p in sorted(((source / "scenes") if (source / "scenes").is_dir()
                                                                 else source if source.is_dir()
                                                                 else source.parent / "scenes").glob("*.json"))])
        for scene in originals:
            back_file = exported / "scenes" / f"{Path(scene['image_filename']).stem}.json"
            lost = field_differences(scene, json.loads(back_file.read_text()))
            counts["scene files compared"] += 1
            counts["scene fields lost"] += len(lost)
    return counts


def sequence_round_trip(demo_repo: Path | None, out: Path) -> Counter:
    """MuBlE's recorded sequences imported with their scenes and exported back (all 10 when the checkout is
    given, else the 2 in tests/data), every MuBlE field compared."""
    counts: Counter = Counter()
    source = (demo_repo / "demo_output" / "sequence_generation") if demo_repo else None
    source = source if source and source.is_dir() else Path(__file__).resolve().parents[1] / "tests/data/muble" \
        / "demo_output" / "sequence_generation"
    inputs = Path(__file__).resolve().parents[1] / "tests/data/muble/demo/demo_input"
    import_muble(inputs, out / "seq-import", sequences=source)
    export_muble(out / "seq-import", "demo", out / "seq-export")
    for path in sorted(source.glob("*/sequence.json")):
        original = json.loads(path.read_text())
        back = json.loads((out / "seq-export" / "sequences" / path.parent.name / "sequence.json").read_text())
        counts["sequences compared"] += 1
        counts["sequence steps"] += len(original["observations"])
        counts["sequence fields lost"] += len(field_differences(original, back))
    return counts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--demo", type=Path, default=Path(__file__).resolve().parents[1] / "tests/data/muble")
    args = parser.parse_args()
    root = muble_checkout()
    code = MubleCode(root) if root else None
    print(f"MuBlE checkout: {root or 'none (set SHOPVRB2_MUBLE_SRC): spec checks only'}")
    for split, private in (("train", False), ("val", False), ("test", True)):
        folder = args.out / f"export-{split}"
        export_muble(args.dataset, split, folder, include_private=private)
        print(split, dict(sorted(judge_export(code, folder, split).items())))
    print("round trip", dict(sorted(round_trip(args.demo, args.out).items())))
    print("MuBlE demo exported back:", dict(sorted(judge_export(code, args.out / "export-0", "demo").items())))
    print("sequence round trip", dict(sorted(sequence_round_trip(root, args.out).items())))
    print("MuBlE sequences exported back:", dict(sorted(judge_export(code, args.out / "seq-export", "demo").items())))


if __name__ == "__main__":
    main()
