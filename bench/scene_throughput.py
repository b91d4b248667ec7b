"""Scene-generation throughput: world build, render costs, per-stage breakdown, 1 vs 2 workers end to end.

Run: ``.venv/bin/python bench/scene_throughput.py [--scenes 60] [--repeats 3]``. The machine is shared and
its speed drifts by up to ~1.7x, so every figure is a median of repeats and the physics figure is given as
a ratio to raw ``mujoco.mj_step`` on the same model, measured in the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import tempfile
import time
from collections import defaultdict
from pathlib import Path

os.environ.setdefault("LP_NUM_THREADS", "1")

import shopvrb2  # noqa: E402,I001  (headless GL first)
import mujoco  # noqa: E402
from shopvrb2.generators import scenes as scenes_module  # noqa: E402
from shopvrb2.generators.config import GenerateConfig, SceneSettings  # noqa: E402
from shopvrb2.generators.pipeline import generate  # noqa: E402
from shopvrb2.render import SceneRenderer  # noqa: E402
from shopvrb2.world import assembly  # noqa: E402

TIMERS: dict[str, list[float]] = defaultdict(list)


def timed(name, fn):
    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            TIMERS[name].append(time.perf_counter() - t0)

    return wrapper


def median_time(fn, repeats: int) -> float:
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def world_and_render(repeats: int) -> dict:
    build = assembly.build_world.__wrapped__  # uncached
    world_s = median_time(lambda: build("shop-vrb2"), repeats)
    world = assembly.build_world("shop-vrb2")
    data = world.new_data()
    mujoco.mj_forward(world.model, data)
    context_s = median_time(lambda: SceneRenderer(world).close(), repeats)
    with SceneRenderer(world) as renderer:
        renderer.rgb_depth(data)
        rgbd_s = median_time(lambda: renderer.rgb_depth(data), 5 * repeats)
        seg_s = median_time(lambda: renderer.geom_ids(data), 5 * repeats)
    return {"world_build_s": world_s, "render_context_s": context_s, "rgb_depth_frame_s": rgbd_s,
            "segmentation_frame_s": seg_s}


def physics_ratio(repeats: int) -> dict:
    """Raw mj_step rate on the pooled model vs the settle loop (early-stopping chunks) on a staged scene."""
    gen = scenes_module.SceneGenerator("shop-vrb2", SceneSettings())
    gen.make(0, seed=0, split="train")  # leaves a staged, settled scene in gen.data
    model, data = gen.world.model, gen.data
    steps = 500
    raw = median_time(lambda: mujoco.mj_step(model, data, nstep=steps), repeats)
    from shopvrb2.world.staging import settle

    chunked = median_time(lambda: settle(gen.world, data, steps * model.opt.timestep, rest_speed=-1.0), repeats)
    gen.close()
    return {"raw_mj_step_per_s": steps / raw, "settle_loop_steps_per_s": steps / chunked, "settle_vs_raw": raw / chunked}


def per_scene(n: int) -> dict:
    """Median seconds per scene in one process and where they go."""
    scenes_module.encode_png = timed("png encode", scenes_module.encode_png)
    scenes_module.encode_rle = timed("RLE masks", scenes_module.encode_rle)
    scenes_module.settle = timed("settle physics", scenes_module.settle)
    SceneRenderer.rgb_depth = timed("render RGB-D", SceneRenderer.rgb_depth)
    SceneRenderer.geom_ids = timed("render segmentation", SceneRenderer.geom_ids)
    gen = scenes_module.SceneGenerator("shop-vrb2", SceneSettings())
    gen.make(10_000, seed=1, split="train")
    TIMERS.clear()
    totals, attempts = [], []
    for i in range(n):
        t0 = time.perf_counter()
        attempts.append(gen.make(i, seed=1, split="train").attempts)
        totals.append(time.perf_counter() - t0)
    gen.close()
    total = sum(totals)
    shares = {name: sum(v) / total for name, v in TIMERS.items()}
    shares["sampling, placement, records"] = 1.0 - sum(shares.values())
    return {"scene_s_median": statistics.median(totals), "stage_share": shares,
            "resampled_fraction": sum(a > 1 for a in attempts) / n}


def end_to_end(n: int, workers: int) -> float:
    """Scenes per second of the whole job (sample → write shards), fresh worker processes included."""
    out = Path(tempfile.mkdtemp(prefix="shopvrb2-bench-"))
    try:
        t0 = time.perf_counter()
        generate(GenerateConfig(scenes=n, seed=3, shard_size=max(1, n // (2 * max(workers, 1)))), out / "d", workers=workers)
        return n / (time.perf_counter() - t0)
    finally:
        shutil.rmtree(out)


def steal_fraction(fn):
    """Run ``fn`` and return (its result, the share of CPU time the hypervisor stole meanwhile).

    On a shared VM a high steal share (the ``st`` column of vmstat) makes every timing here meaningless."""
    def read():
        fields = [int(v) for v in open("/proc/stat").readline().split()[1:]]
        return fields[7], sum(fields)

    s0, t0 = read()
    result = fn()
    s1, t1 = read()
    return result, (s1 - s0) / max(1, t1 - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=60, help="scenes per end-to-end run")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", type=Path, default=None, help="also write the figures here")
    args = parser.parse_args()
    results = {"machine": f"{os.cpu_count()} cores", "shopvrb2": shopvrb2.__version__}

    def run_all():
        results.update(world_and_render(args.repeats))
        results.update(physics_ratio(args.repeats))
        results.update(per_scene(args.scenes))
        for workers in (1, 2):
            rates = [end_to_end(args.scenes, workers) for _ in range(args.repeats)]
            results[f"scenes_per_s_{workers}_workers"] = statistics.median(rates)

    _, results["cpu_steal_fraction"] = steal_fraction(run_all)
    results["projected_12000_min_2_workers"] = 12000 / results["scenes_per_s_2_workers"] / 60
    print(json.dumps(results, indent=2))
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
