"""Dataset statistics for ``shopvrb2 info``: counts, attribute and weight distributions, split sizes."""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

import numpy as np

from shopvrb2.io.dataset import shard_paths
from shopvrb2.io.manifest import read_manifest
from shopvrb2.io.shards import read_table


def dataset_stats(root: Path | str) -> dict:
    """Summary statistics of a dataset folder, read from the object columns only (images are not loaded)."""
    root = Path(root)
    manifest = read_manifest(root)
    attributes = {k: Counter() for k in ("name", "material", "colour", "size")}
    weights: dict[str, list[float]] = {}
    per_scene: Counter = Counter()
    halves = Counter()
    attempts: list[int] = []
    families: Counter = Counter()
    family_resampled: Counter = Counter()
    lengths: list[int] = []
    program_lengths: list[int] = []
    vocabulary: set[str] = set()
    for split, n in manifest.counts.items():
        if n == 0 or manifest.split_kind(split) == "challenge":  # a challenge split publishes no rows
            continue
        for path in shard_paths(root, split):
            table = read_table(path, columns=["objects", "attempts", "instruction", "family", "program",
                                              "instruction_resamples"])
            attempts += table.column("attempts").to_pylist()
            families.update(f for f in table.column("family").to_pylist() if f)  # '' = withheld
            for family, resamples in zip(table.column("family").to_pylist(),
                                         table.column("instruction_resamples").to_pylist(), strict=True):
                if family:
                    family_resampled[family] += resamples > 0
            for text in table.column("instruction").to_pylist():
                words = re.findall(r"[a-z0-9'-]+", text.lower())
                lengths.append(len(words))
                vocabulary.update(words)
            program_lengths += [len(p) for p in table.column("program").to_pylist() if p]
            for objects in table.column("objects").to_pylist():
                per_scene[len(objects)] += 1
                for o in objects:
                    for k, counter in attributes.items():
                        counter[o[k]] += 1
                    if o["weight_g"] is not None:  # withheld in a private split's public rows
                        weights.setdefault(o["name"], []).append(o["weight_g"])
                    halves["left (y<0)" if o["position"][1] < 0 else "right (y>0)"] += 1
    weight_table = {
        name: {"count": len(w), "min": float(np.min(w)), "median": float(np.median(w)), "max": float(np.max(w))}
        for name, w in sorted(weights.items())
    }
    return {
        "dataset": manifest.dataset,
        "seed": manifest.seed,
        "format_version": manifest.format_version,
        "splits": manifest.counts,
        "split_kinds": {split: manifest.split_kind(split) for split in manifest.counts},
        "levels": [level.model_dump() for level in manifest.levels],
        "scenes": sum(manifest.counts.values()),
        "shards": len(manifest.shards),
        "objects_per_scene": dict(sorted(per_scene.items())),
        "table_halves": dict(halves),
        "resampled_fraction": sum(a > 1 for a in attempts) / max(1, len(attempts)),
        "families": dict(sorted(families.items())),
        "family_resampled_fraction": {f: family_resampled[f] / n for f, n in sorted(families.items())},
        "instruction_words": _spread(lengths),
        "program_nodes": _spread(program_lengths),
        "vocabulary_size": len(vocabulary),
        "attributes": {k: dict(c.most_common()) for k, c in attributes.items()},
        "weights_g": weight_table,
    }


def _spread(values: list[int]) -> dict:
    if not values:
        return {}
    return {"min": int(np.min(values)), "median": float(np.median(values)), "max": int(np.max(values))}
