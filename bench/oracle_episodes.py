"""Oracle demonstrations: success per family with the failure reasons, seconds per episode, sequence
lengths, and the control loop's physics steps per second against raw ``mujoco.mj_step`` on the same model,
measured in the same worker: the episode's own ``mj_step`` calls are recorded (controls and step counts) and
replayed raw from the same staged scene, so both pass through the same states.

Run: ``.venv/bin/python bench/oracle_episodes.py --episodes 100 --workers 2 [--families stack] [--images]``;
``--no-rates`` skips the replay and the raw rates (about half of the bench's time) for success figures only.
Scenes are generated on the fly (seeded, family-conditioned, as ``shopvrb2 generate`` does); scene
generation time is not counted in the episode seconds.
"""

from __future__ import annotations

import argparse
import collections
import json
import statistics
import sys
import time
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np

import shopvrb2  # noqa: F401
from shopvrb2.parallel import make_executor

CHUNK = 10  # episodes per work item


@dataclass(frozen=True)
class Episode:
    family: str
    index: int
    outcome: str
    reason: str
    success: bool
    generate_s: float  # generating the scene (sampling, settling, rendering)
    wall_s: float
    sim_s: float
    primitives: int
    loop_steps_per_s: float  # physics steps over the episode's wall time (reset, planning and states included)
    # None under --no-rates:
    replayed_steps_per_s: float | None  # the episode's own mj_step calls and controls, replayed raw
    replay_exact: bool | None  # the replay ended in the episode's final state
    raw_steps_per_s: float | None  # raw mj_step from the initial state, on the episode's physics world
    pooled_raw_steps_per_s: float | None  # raw mj_step on the pooled world with the same scene staged


@lru_cache(maxsize=1)
def _setup(images: bool, dataset: str = "shop-vrb2"):
    from shopvrb2.generators.config import SceneSettings
    from shopvrb2.generators.demonstrations import KeyframeCamera
    from shopvrb2.generators.scenes import SceneGenerator
    from shopvrb2.sim.simulation import Simulation

    generator = SceneGenerator(dataset, SceneSettings())
    sim = Simulation(generator.world)
    return generator, sim, KeyframeCamera(sim, 320, 240) if images else None


def _raw_rate(sim, scene, steps: int = 1000) -> tuple[float, float]:
    """Raw ``mj_step`` rates from the episode's initial state: on its physics world, and on the pooled world."""
    from shopvrb2.world.staging import stage_scene

    sim.reset(scene, 0)
    t0 = time.perf_counter()
    mujoco.mj_step(sim.model, sim.data, nstep=steps)
    rate = steps / (time.perf_counter() - t0)
    data = sim.pool.new_data()
    stage_scene(sim.pool, data, scene)
    t0 = time.perf_counter()
    mujoco.mj_step(sim.pool.model, data, nstep=steps)
    return rate, steps / (time.perf_counter() - t0)


class _StepRecorder:
    """Records the controls and step counts of every ``mujoco.mj_step`` call made inside the block, and the
    actuator parameters wherever the episode changed them (the squeeze sets the finger servos' force range
    and bias: force control at 2 and 6 N); a replay without them ran the squeeze at the default grip."""

    def __init__(self) -> None:
        self.calls: list[tuple[np.ndarray, int, tuple[np.ndarray, np.ndarray] | None]] = []
        self._step = mujoco.mj_step
        self._params: tuple[np.ndarray, np.ndarray] | None = None

    def __enter__(self) -> _StepRecorder:
        def step(model, data, nstep=1):
            params = None
            if self._params is None or not (np.array_equal(self._params[0], model.actuator_forcerange)
                                            and np.array_equal(self._params[1], model.actuator_biasprm)):
                params = self._params = (model.actuator_forcerange.copy(), model.actuator_biasprm.copy())
            self.calls.append((data.ctrl.copy(), nstep, params))
            self._step(model, data, nstep=nstep)

        mujoco.mj_step = step
        return self

    def __exit__(self, *exc) -> None:
        mujoco.mj_step = self._step

    @property
    def steps(self) -> int:
        return sum(n for _, n, _ in self.calls)


def _replayed_rate(sim, scene, calls: list) -> tuple[float, bool]:
    """Raw ``mj_step`` through exactly the episode's states: its recorded controls and actuator parameters,
    from the staged scene; and whether the replay ended in the episode's final state."""
    from shopvrb2.world.staging import stage_scene

    final = sim.data.qpos.copy()
    stage_scene(sim.world, sim.data, scene)
    sim.robot.reset()
    model, data = sim.model, sim.data
    t0 = time.perf_counter()
    for ctrl, nstep, params in calls:
        if params is not None:
            model.actuator_forcerange[:], model.actuator_biasprm[:] = params
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data, nstep=nstep)
    rate = sum(n for _, n, _ in calls) / (time.perf_counter() - t0)
    return rate, bool(np.array_equal(final, data.qpos))


def run_chunk(item: tuple[int, str, int, int, int, bool, str, bool]) -> list[Episode]:
    """Episodes ``start``..``start+count`` of one family (runs in a worker)."""
    from shopvrb2.generators.demonstrations import demonstrate
    from shopvrb2.generators.templates import builtin_templates

    family_index, extensions, start, count, seed, images, dataset, rates = item
    generator, sim, camera = _setup(images, dataset)
    template = builtin_templates(tuple(e for e in extensions.split(",") if e))[family_index]
    episodes = []
    for k in range(start, start + count):
        index = family_index * 100_000 + k
        t0 = time.perf_counter()
        scene = generator.make(index, seed, "train", template)
        generate_s = time.perf_counter() - t0
        with _StepRecorder() as recorder:
            t0 = time.perf_counter()
            demo = demonstrate(sim, scene, seed * 1_000_003 + index, camera)
            wall = time.perf_counter() - t0
        replayed, exact = _replayed_rate(sim, scene, recorder.calls) if rates else (None, None)
        raw, pooled = _raw_rate(sim, scene) if rates else (None, None)
        episodes.append(Episode(template.family, index, demo.outcome, demo.reason, demo.success, generate_s, wall,
                                demo.sim_seconds,
                                demo.primitives, recorder.steps / wall, replayed, exact, raw, pooled))
    return episodes


def _rates(episodes: list[Episode]) -> dict:
    """The control loop against raw ``mj_step``: medians over the episodes."""
    return {
        "loop_vs_raw_median": round(statistics.median(e.loop_steps_per_s / e.replayed_steps_per_s for e in episodes), 3),
        "replayed_mj_step_per_s_median": round(statistics.median(e.replayed_steps_per_s for e in episodes)),
        "replays_exact": f"{sum(e.replay_exact for e in episodes)}/{len(episodes)}",
        "loop_vs_raw_from_initial_state_median": round(statistics.median(
            e.loop_steps_per_s / e.raw_steps_per_s for e in episodes), 3),
        "raw_mj_step_per_s_median": round(statistics.median(e.raw_steps_per_s for e in episodes)),
        "raw_pooled_world_mj_step_per_s_median": round(statistics.median(e.pooled_raw_steps_per_s for e in episodes)),
        "scene_world_vs_pooled_step_time_median": round(statistics.median(
            e.pooled_raw_steps_per_s / e.raw_steps_per_s for e in episodes), 3),
    }


def main() -> None:
    from shopvrb2.generators.templates import builtin_templates

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100, help="per family")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--families", default="", help="comma list (default: every family loaded)")
    parser.add_argument("--extensions", default="", help="e.g. stiffness")
    parser.add_argument("--images", action="store_true", help="render keyframes (320x240) as generate does")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--dataset", default="shop-vrb2", help="shop-vrb2 or ycb-vrb")
    parser.add_argument("--no-rates", action="store_true", help="skip the replay and raw rates (success only)")
    parser.add_argument("--out", type=Path, default=Path("bench/results/oracle_episodes.json"))
    args = parser.parse_args()
    templates = builtin_templates(tuple(e for e in args.extensions.split(",") if e))
    wanted = set(args.families.split(",")) if args.families else {t.family for t in templates}
    items = [(f, args.extensions, start, min(CHUNK, args.episodes - start), args.seed, args.images, args.dataset,
              not args.no_rates)
             for f, t in enumerate(templates) if t.family in wanted for start in range(0, args.episodes, CHUNK)]
    t0 = time.perf_counter()
    with make_executor("local", args.workers) as pool:
        episodes = [e for chunk in pool.map_unordered(run_chunk, items) for e in chunk]
    elapsed = time.perf_counter() - t0
    by_family = collections.defaultdict(list)
    for e in sorted(episodes, key=lambda e: e.index):
        by_family[e.family].append(e)
    table = {}
    for family, eps in by_family.items():
        lengths = [e.primitives for e in eps]
        table[family] = {"episodes": len(eps), "success": round(sum(e.success for e in eps) / len(eps), 3),
                         "median_s": round(statistics.median(e.wall_s for e in eps), 2),
                         "median_sim_s": round(statistics.median(e.sim_s for e in eps), 1),
                         "primitives_min_median_max": [min(lengths), statistics.median(lengths), max(lengths)]}
        print(f"{family:28s} {sum(e.success for e in eps)}/{len(eps)}  median {table[family]['median_s']} s "
              f"(sim {table[family]['median_sim_s']} s)  primitives {table[family]['primitives_min_median_max']}")
    failures = collections.Counter(f"{e.family}: {e.outcome} {e.reason}".strip() for e in episodes if not e.success)
    result = {"families": table, "failures": dict(failures.most_common()),
              "loop_steps_per_s_median": round(statistics.median(e.loop_steps_per_s for e in episodes))}
    if not args.no_rates:
        result.update(_rates(episodes))
    result.update({
        "median_s_per_episode": round(statistics.median(e.wall_s for e in episodes), 3),
        "bench_elapsed_s": round(elapsed, 1),  # includes the replays and raw-rate measurements unless --no-rates
        # scene generation plus demonstration, per episode, on `workers` parallel workers
        "projected_hours_12000_scenes_with_demos": round(
            12000 * statistics.fmean(e.generate_s + e.wall_s for e in episodes) / args.workers / 3600, 2),
        "workers": args.workers, "images": args.images, "seed": args.seed, "dataset": args.dataset,
        "command": "bench/oracle_episodes.py " + " ".join(sys.argv[1:]),
        "episodes": [asdict(e) for e in episodes if not e.success],
    })
    print(json.dumps({k: v for k, v in result.items() if k not in ("families", "episodes")}, indent=2))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
