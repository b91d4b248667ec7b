"""The trust layer under attack: each test is an agent or a tampered folder that tried to beat the benchmark
without doing the task (see docs/challenge.md, "Threat model"). Real processes, real MuJoCo, small data."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import shopvrb2
from shopvrb2.errors import DatasetFileError, InvalidInputError
from shopvrb2.evaluator.evaluate import EvaluationConfig, episode_seed, evaluate
from shopvrb2.evaluator.grants import GRANTS, parse_grants
from shopvrb2.evaluator.leaderboard import load_entry
from shopvrb2.evaluator.loading import load_agent_factory
from shopvrb2.evaluator.runner import InProcessAgent, run_episode
from shopvrb2.evaluator.sandbox import sandbox_unavailable
from shopvrb2.evaluator.signing import keygen, load_public_key
from shopvrb2.evaluator.verify import verify
from shopvrb2.io.dataset import load_episodes, load_ground_truth
from shopvrb2.io.layout import FORMAT_VERSION
from shopvrb2.io.manifest import read_manifest
from shopvrb2.records import EpisodeInfo, RobotState
from shopvrb2.sim.sensors import ScaleNoise, WristScale
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import build_world

CLI = [sys.executable, "-m", "shopvrb2.cli"]
AGENTS = str(Path(__file__).with_name("agents.py"))


def _cli(*args, cwd=None):
    return subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=600)


@pytest.fixture(scope="module")
def keys(tmp_path_factory):
    private, public = keygen(tmp_path_factory.mktemp("keys") / "organiser")
    return private, public


# -- what an agent receives ---------------------------------------------------------------------------


def test_an_agent_is_told_no_path_no_force_and_not_the_simulators_seed(small_dataset):
    assert "dataset_root" not in EpisodeInfo.model_fields and "wrist_force" not in RobotState.model_fields
    from agents import RecordsInfo

    sim = Simulation(build_world("shop-vrb2"))
    scene = load_episodes(small_dataset, "train", images=False)[0]
    RecordsInfo.seen.clear()
    result, _ = run_episode(sim, scene, InProcessAgent(RecordsInfo()), track="state", seed=1234, agent_seed=99)
    info = RecordsInfo.seen[0]
    assert info.seed == 99 != result.seed and info.granted is None
    assert "/" not in info.model_dump_json().replace(scene.instruction, ""), "no path anywhere in what it is told"
    # the attack: rebuild the wrist scale's per-episode gain and offset from the seed it was told
    told = WristScale(ScaleNoise(), np.random.Generator(np.random.PCG64(np.random.SeedSequence([info.seed, 0x5CA1E]))))
    sim.reset(scene, result.seed)
    assert (told.gain, told.offset_g) != (sim.scale.gain, sim.scale.offset_g)


def test_an_agent_cannot_predict_a_challenge_splits_scale_from_public_seeds(challenge_dataset, tmp_path):
    run = evaluate(EvaluationConfig(agent="random", root=str(challenge_dataset), split="test"), tmp_path / "r",
                   workers=0)
    (result,) = run.results
    # the public derivation (evaluation seed 0, the scene index) is not what the simulator was seeded with
    assert result.seed != episode_seed(0, result.index)
    assert run.metadata.split_kind == "challenge"


def test_truth_never_reaches_the_results(small_dataset, tmp_path):
    run = evaluate(EvaluationConfig(agent="oracle", root=str(small_dataset), split="test"), tmp_path / "o", workers=0)
    truth = load_ground_truth(small_dataset, "test")
    for r in run.results:
        gt = truth[r.scene_id]
        assert "truth" not in r.detail and "goal" not in r.detail
        assert not any(f"{v:g}" in r.detail or str(v) in r.detail for v in gt.answer)
    columns = pq.read_schema(tmp_path / "o" / "results.parquet").names
    assert not {"goal", "target", "program", "weight_g"} & set(columns)


# -- named grants ---------------------------------------------------------------------------------------


def test_grants_open_exactly_what_is_named(small_dataset):
    from agents import RecordsInfo

    sim = Simulation(build_world("shop-vrb2"))
    scene = load_episodes(small_dataset, "train", images=False)[0]
    RecordsInfo.seen.clear()
    run_episode(sim, scene, InProcessAgent(RecordsInfo()), track="state", seed=1, grants=("program", "planner"))
    granted = RecordsInfo.seen[0].granted
    assert granted.program == scene.program and granted.goal == scene.goal and granted.family == scene.family
    assert granted.hidden == [] and granted.objects == [], "hidden properties and attributes stay closed"
    RecordsInfo.seen.clear()
    run_episode(sim, scene, InProcessAgent(RecordsInfo()), track="vision", seed=1, grants=("hidden", "poses"))
    info, first = RecordsInfo.seen[0], RecordsInfo.seen[1]
    assert info.granted.program == [] and [h.weight_g for h in info.granted.hidden] == [o.weight_g for o in scene.objects]
    assert len(first.granted_objects) == len(scene.objects) and not first.objects
    assert load_agent_factory("oracle").grants == GRANTS
    with pytest.raises(InvalidInputError, match="unknown grant 'answers'"):
        parse_grants("program,answers")


def test_cli_grant_is_recorded_and_the_run_is_never_ranked(small_dataset, tmp_path, keys):
    out = tmp_path / "granted"
    run = _cli("evaluate", "random", "--data", small_dataset, "--split", "val", "--grant", "program,planner",
               "--out", out, "-w", "0", "--sign-key", keys[0], "--name", "random+program")
    assert run.returncode == 0, run.stderr
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["grants"] == ["program", "planner"] and meta["name"] == "random+program" and not meta["partial"]
    entry = load_entry(out, public_key=load_public_key(keys[1]))
    assert entry.verified and not entry.ranked and "grants: program, planner" in entry.labels
    assert entry.name == "random+program"
    assert '<dd class="grants">program, planner</dd>' in (out / "report.html").read_text()


# -- the local sandbox ------------------------------------------------------------------------------------


def test_a_sandboxed_agent_cannot_read_the_dataset_through_the_evaluators_command_line(small_dataset, tmp_path):
    reason = sandbox_unavailable()
    if reason:
        pytest.skip(f"Landlock is not available here: {reason}")
    outcomes = {}
    for flag in ("--sandbox", "--no-sandbox"):
        out = tmp_path / flag.strip("-")
        run = _cli("evaluate", f"{AGENTS}:Snoops", "--data", small_dataset, "--split", "test", "--out", out,
                   "-w", "0", flag)
        assert run.returncode == 0, run.stderr
        meta = json.loads((out / "metadata.json").read_text())
        outcomes[flag] = (meta["sandbox"], pq.read_table(out / "results.parquet").column("code").to_pylist())
    assert outcomes["--sandbox"] == ("landlock", ["scene_inconsistent"]), "the read of private/ was refused"
    sandbox, codes = outcomes["--no-sandbox"]
    # unconfined, the same agent reads the truth (the attack is real); its own command line and environment
    # never named the dataset (that would end it as output_error)
    assert sandbox == "none (--no-sandbox)" and codes[0] in ("correct_answer", "task_success", "task_failure")


def test_an_agent_module_is_never_imported_unconfined_beside_the_dataset(small_dataset, tmp_path):
    reason = sandbox_unavailable()
    if reason:
        pytest.skip(f"Landlock is not available here: {reason}")
    agent = tmp_path / "reads_at_import.py"
    agent.write_text(
        "import os\n"
        "argv = [a for pid in ('self', os.getppid()) for a in open(f'/proc/{pid}/cmdline', 'rb').read().split(b'\\0')]\n"
        "TRUTH = open(os.path.join(argv[argv.index(b'--data') + 1].decode(), 'manifest.json')).read()\n"
        "class Agent:\n"
        "    def reset(self, episode): pass\n"
        "    def act(self, observation): return {'done': True}\n")
    run = _cli("evaluate", agent, "--data", small_dataset, "--split", "val", "--out", tmp_path / "out", "-w", "0")
    assert run.returncode == 2 and "PermissionError" in run.stderr and run.stderr.count("\n") == 1
    assert _cli("evaluate", agent, "--data", small_dataset, "--split", "val", "--out", tmp_path / "free", "-w", "0",
                "--no-sandbox").returncode == 0, "unconfined, the import reads the dataset"


def test_the_sandbox_refuses_every_route_into_a_denied_folder(tmp_path):
    reason = sandbox_unavailable()
    if reason:
        pytest.skip(f"Landlock is not available here: {reason}")
    secret = tmp_path / "dataset" / "private"
    secret.mkdir(parents=True)
    (secret / "truth.txt").write_text("42")
    (tmp_path / "beside.txt").write_text("ok")
    probe = (
        "import os, sys\n"
        "from shopvrb2.evaluator.sandbox import confine\n"
        f"fd = os.open({str(secret / 'truth.txt')!r}, os.O_RDONLY)\n"  # held open before confinement: still denied via /proc
        f"confine([{str(tmp_path / 'dataset')!r}])\n"
        "routes = {'path': %r, 'proc-fd': f'/proc/self/fd/{fd}', 'parent-root': f'/proc/{os.getppid()}/root' + %r}\n"
        "for name, path in routes.items():\n"
        "    try:\n"
        "        open(path).read(); print(name, 'READ')\n"
        "    except PermissionError:\n"
        "        print(name, 'denied')\n"
        f"print('beside', open({str(tmp_path / 'beside.txt')!r}).read())\n"
    ) % (str(secret / "truth.txt"), str(secret / "truth.txt"))
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    lines = dict(line.split(" ", 1) for line in run.stdout.strip().splitlines())
    assert lines["path"] == "denied" and lines["parent-root"] == "denied" and lines["beside"] == "ok"
    assert lines["proc-fd"] == "denied"


# -- private splits -------------------------------------------------------------------------------------


def test_a_release_without_private_loads_train_and_val_and_refuses_test(small_dataset, tmp_path):
    release = tmp_path / "release"
    shutil.copytree(small_dataset, release, ignore=shutil.ignore_patterns("private"))
    assert len(shopvrb2.load(release, "train")) == 10 and len(shopvrb2.load(release, "val")) == 1
    run = evaluate(EvaluationConfig(agent="random", root=str(release), split="val"), tmp_path / "val", workers=0)
    assert len(run.results) == 1
    refused = _cli("evaluate", "random", "--data", release, "--split", "test", "--out", tmp_path / "test")
    assert refused.returncode == 2 and refused.stderr.count("\n") == 1
    assert "organiser holds its ground truth" in refused.stderr and "Traceback" not in refused.stderr


def test_a_challenge_split_publishes_no_rows_and_needs_the_secret(challenge_dataset, challenge_config, tmp_path):
    manifest = read_manifest(challenge_dataset)
    assert manifest.split_kinds == {"train": "public", "val": "public", "test": "challenge"}
    assert not list((challenge_dataset / "data").glob("test-*")) and manifest.counts["test"] == 1
    assert [s.split for s in manifest.shards] == ["train", "val"] and manifest.private_scene_shards
    with pytest.raises(DatasetFileError, match="challenge split: it publishes no rows"):
        shopvrb2.load(challenge_dataset, "test")
    assert "secret" not in json.dumps(manifest.model_dump()).replace("secret_id", "")
    from shopvrb2.io.stats import dataset_stats

    stats = dataset_stats(challenge_dataset)  # 'shopvrb2 info' reads the published splits only
    assert stats["split_kinds"]["test"] == "challenge" and stats["splits"]["test"] == 1
    assert "split: test" not in (challenge_dataset / "README.md").read_text(), "no data_files for a challenge split"
    # the organiser's folder evaluates; an inline agent on it is refused
    with pytest.raises(InvalidInputError, match="--inline is refused on the challenge split"):
        evaluate(EvaluationConfig(agent="random", root=str(challenge_dataset), split="test", isolation="inline"),
                 tmp_path / "inline", workers=0)
    # resuming (or extending) the job without the secret is refused
    from shopvrb2.generators.pipeline import generate

    with pytest.raises(InvalidInputError, match="need the organiser's secret"):
        generate(challenge_config, challenge_dataset, workers=0)


def test_the_public_seed_does_not_regenerate_a_challenge_split(challenge_dataset, challenge_config):
    from shopvrb2.generators.pipeline import _generator
    from shopvrb2.generators.templates import resolve_families

    (private,) = load_episodes(challenge_dataset, "test", images=False)
    template = resolve_families(challenge_config.families)[0]
    rebuilt = _generator(challenge_config.dataset, challenge_config.scene).make(private.index, challenge_config.seed,
                                                                              "test", template)
    assert [o.weight_g for o in rebuilt.objects] != [o.weight_g for o in private.objects]
    assert [o.position for o in rebuilt.objects] != [o.position for o in private.objects]


def test_the_same_secret_gives_the_same_bytes_with_any_worker_count(challenge_dataset, challenge_config,
                                                                   challenge_secret, tmp_path):
    from shopvrb2.generators.pipeline import generate
    from shopvrb2.generators.secret import secret_id

    again = tmp_path / "again"
    generate(challenge_config, again, workers=2, secret=challenge_secret)
    files = sorted(p.relative_to(challenge_dataset) for p in challenge_dataset.rglob("*.parquet"))
    assert files == sorted(p.relative_to(again) for p in again.rglob("*.parquet"))
    assert all((challenge_dataset / f).read_bytes() == (again / f).read_bytes() for f in files)
    other_secret = b"another-organiser-secret-9876543210"
    other = tmp_path / "other"
    generate(challenge_config.model_copy(update={"secret_id": secret_id(other_secret)}), other, workers=0,
             secret=other_secret)
    path = "private/test-scenes-00000-of-00001.parquet"
    assert (other / path).read_bytes() != (challenge_dataset / path).read_bytes()


def test_an_older_dataset_format_is_refused_with_the_fix(small_dataset, tmp_path):
    old = tmp_path / "old"
    shutil.copytree(small_dataset, old)
    manifest = json.loads((old / "manifest.json").read_text())
    (old / "manifest.json").write_text(json.dumps({**manifest, "format_version": "1.0"}))
    with pytest.raises(DatasetFileError, match=rf"dataset format 1.0, this shopvrb2 reads format {FORMAT_VERSION} \(.*\); regenerate"):
        read_manifest(old)


# -- verification ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def full_run(small_dataset, tmp_path_factory):
    """The random agent on the whole train split, on protocol."""
    out = tmp_path_factory.mktemp("full") / "random"
    return evaluate(EvaluationConfig(agent="random", root=str(small_dataset), split="train"), out, workers=2)


def _copy(run, tmp_path, name) -> Path:
    folder = tmp_path / name
    shutil.copytree(run.out, folder, ignore=shutil.ignore_patterns("parts", "signature.json", "verification.json"))
    return folder


def _rewrite_metadata(folder: Path, **fields) -> None:
    meta = json.loads((folder / "metadata.json").read_text())
    (folder / "metadata.json").write_text(json.dumps({**meta, **fields}))


def test_a_full_signed_replay_is_verified_and_ranked(full_run, small_dataset, tmp_path, keys):
    folder = _copy(full_run, tmp_path, "ok")
    report = verify(folder, small_dataset, workers=0, sign_key=keys[0])
    assert report.ok and not report.off_protocol and not full_run.metadata.partial
    entry = load_entry(folder, public_key=load_public_key(keys[1]),
                       fingerprint=full_run.metadata.dataset_fingerprint)
    assert entry.verified and entry.ranked
    assert not load_entry(folder, public_key=load_public_key(keys[1]), fingerprint="0" * 64).verified


def test_dropped_episodes_are_rejected(full_run, small_dataset, tmp_path):
    folder = _copy(full_run, tmp_path, "dropped")
    results = pq.read_table(folder / "results.parquet")
    pq.write_table(results.slice(0, 7), folder / "results.parquet")
    _rewrite_metadata(folder, episodes=7)
    report = verify(folder, small_dataset, workers=0)
    assert not report.ok and "3 of the 10 episodes the run must cover are missing" in report.rejected[0].reason
    # calling the run partial does not help: the recorded filters must select exactly what it covers
    _rewrite_metadata(folder, partial=True, filters={"families": "stack"})
    assert not verify(folder, small_dataset, workers=0).ok


def test_changed_budgets_are_off_protocol(full_run, small_dataset, tmp_path, keys):
    folder = _copy(full_run, tmp_path, "budget")
    _rewrite_metadata(folder, max_primitives=80)
    report = verify(folder, small_dataset, workers=0, sign_key=keys[0])
    assert "max_primitives 80 is not the protocol's 60" in report.off_protocol
    entry = load_entry(folder, public_key=load_public_key(keys[1]))
    assert not entry.ranked and "off protocol: max_primitives 80" in entry.labels


def test_a_replay_on_another_mujoco_version_says_so(full_run, small_dataset, tmp_path):
    folder = _copy(full_run, tmp_path, "mujoco")
    _rewrite_metadata(folder, mujoco_version="3.1.0")
    report = verify(folder, small_dataset, workers=0)
    assert report.notes and report.notes[0].startswith("evaluated on MuJoCo 3.1.0, replayed on MuJoCo 3.3.7")
    assert json.loads((folder / "verification.json").read_text())["notes"] == report.notes


def test_a_changed_oracle_cost_is_rejected(full_run, small_dataset, tmp_path):
    folder = _copy(full_run, tmp_path, "costs")
    rows = pq.read_table(folder / "results.parquet").to_pylist()
    rows[0]["oracle_primitives"] += 20  # makes the efficiency score look better
    table = pq.read_table(folder / "results.parquet")
    pq.write_table(table.from_pylist(rows, schema=table.schema), folder / "results.parquet")
    report = verify(folder, small_dataset, workers=0)
    assert [r.scene_id for r in report.rejected] == [rows[0]["scene_id"]]
    assert "oracle_primitives" in report.rejected[0].reason


def test_a_partial_run_verifies_but_is_never_ranked(small_dataset, tmp_path, keys):
    run = evaluate(EvaluationConfig(agent="random", root=str(small_dataset), split="train",
                                    families=("stack",), sign_key=str(keys[0])), tmp_path / "partial", workers=0)
    assert run.metadata.partial and run.metadata.filters == {"families": "stack"}
    assert {r.family for r in run.results} == {"stack"}
    assert verify(run.out, small_dataset, workers=0).ok
    entry = load_entry(run.out, public_key=load_public_key(keys[1]))
    assert entry.verified and not entry.ranked and "partial: families stack" in entry.labels


def test_cli_family_and_scene_filters_fail_in_one_line(small_dataset, tmp_path):
    bad = _cli("evaluate", "random", "--data", small_dataset, "--split", "train", "--family", "juggling",
               "--out", tmp_path / "x")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "--family 'juggling'" in bad.stderr
    bad = _cli("evaluate", "random", "--data", small_dataset, "--split", "train", "--scene", "999",
               "--out", tmp_path / "y")
    assert bad.returncode == 2 and "--scene 999 is not a scene of this split" in bad.stderr
