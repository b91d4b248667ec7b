"""MuBlE interoperability both ways (issue 18), on a real generated dataset and MuBlE's real demo files.

Exports are checked against the field paths and shapes MuBlE's code reads (shopvrb2.io.muble_spec); with a
MuBlE checkout in SHOPVRB2_MUBLE_SRC, MuBlE's own functions run on them too (muble_harness.py).
"""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pycocotools import mask as mask_utils

import shopvrb2
from shopvrb2.io.convert import export_muble, import_muble
from shopvrb2.io.dataset import load_sequences
from shopvrb2.io.muble_source import field_differences
from shopvrb2.io.muble_spec import INSTRUCTION_READS, MUBLE_ACTIONS, SCENE_READS, SEQUENCE_READS, problems

DEMO = Path(__file__).resolve().parents[1] / "data" / "muble"
INPUT = DEMO / "demo" / "demo_input"
INSTRUCTIONS_81 = DEMO / "demo_output" / "instruction_generation" / "NS_AP_demo_instructions.json"
SEQUENCES = DEMO / "demo_output" / "sequence_generation"


def cli(*args):
    return subprocess.run([sys.executable, "-m", "shopvrb2.cli", *args], capture_output=True, text=True)


def read(path: Path):
    return json.loads(Path(path).read_text())


@pytest.fixture(scope="module")
def exported(small_dataset, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("muble") / "train"
    result = cli("export", str(small_dataset), "--split", "train", "--format", "muble", "--out", str(out))
    assert result.returncode == 0, result.stderr
    (out / "stdout.txt").write_text(result.stdout)
    return out


def sequences_of(folder: Path) -> dict[str, dict]:
    return {p.parent.name: read(p) for p in sorted((folder / "sequences").glob("*/sequence.json"))}


# -- the spec itself: MuBlE's own files pass it, a tampered one does not ------------------------------

def test_the_field_spec_accepts_mubles_own_files():
    for path in [*(INPUT / "scenes").glob("*.json"), *(DEMO / "demo_output/scene_generaion/scenes").glob("*.json")]:
        assert problems(read(path), SCENE_READS) == [], path
    for path in (INPUT / "NS_AP_demo_instructions.json", INSTRUCTIONS_81):
        assert all(problems(i, INSTRUCTION_READS) == [] for i in read(path)["instructions"])
    for path in SEQUENCES.glob("*/sequence.json"):
        assert problems(read(path), SEQUENCE_READS) == [], path


def test_the_field_spec_catches_each_failure_of_the_old_export():
    scene = read(INPUT / "scenes" / "NS_AP_demo_000000.json")
    del scene["camera_params"]["rotation_mode"]
    assert any("rotation_mode: missing" in p for p in problems(scene, SCENE_READS))
    seq = read(SEQUENCES / "NS_AP_demo_000006" / "sequence.json")
    bad = copy.deepcopy(seq)
    bad["info"]["task"]["target"] = [bad["info"]["task"]["target"][0][0]]  # [[2, 4]]: one level too shallow
    bad["observations"][2]["robot"]["action"] = ["weigh", 2]
    del bad["observations_gt"][1]["robot"]["robot_mask"]
    bad["image_paths"][0] = bad["image_paths"][0].replace(".png", ".jpg")
    found = "\n".join(problems(bad, SEQUENCE_READS))
    for path in ("info.task", "observations[2].robot.action", "observations_gt[1].robot.robot_mask", "image_paths"):
        assert path in found


# -- export -------------------------------------------------------------------------------------------

def test_exported_scenes_have_what_mubles_renderer_and_loader_read(exported, small_dataset):
    combined = read(exported / "train_scenes.json")["scenes"]
    singles = sorted((exported / "scenes").glob("*.json"))
    assert len(singles) == len(combined) == 10
    for scene in [*combined, *map(read, singles)]:
        assert problems(scene, SCENE_READS) == []
        assert scene["camera_params"]["rotation_mode"] == "EulerXYZ"
    records = {s.image.path: s for s in shopvrb2.load(small_dataset, "train")}
    for scene in combined:  # the Euler angles describe the same camera as the quaternion
        back = shopvrb2.io.muble.muble_to_scene({**scene, "shopvrb2": None, "camera_params": {
            k: scene["camera_params"][k] for k in ("position", "rotation", "rotation_mode")}})
        q, r = np.asarray(back.camera.orientation), np.asarray(records[scene["image_filename"]].camera.orientation)
        assert min(np.abs(q - r).max(), np.abs(q + r).max()) < 1e-5


def test_instructions_find_their_per_scene_file_and_carry_mubles_fields(exported):
    instructions = read(exported / "train_instructions.json")["instructions"]
    assert len(instructions) == 10
    for item in instructions:
        assert problems(item, INSTRUCTION_READS) == []
        assert (exported / "scenes" / (Path(item["image_filename"]).stem + ".json")).is_file()
        assert item["template_id"] not in ("stack", "pick_up_weight")  # MuBlE's names: stack_simple, pick_up_lightest
        for k, node in enumerate(item["program"]):
            if node["type"] in ("scene", "stack"):
                assert node["input"] is None
            elif node["type"].startswith("filter_") and node["type"] not in ("filter_table_part", "filter_weight"):
                assert node["input"] == node["output"]  # MuBlE's generator writes a filter's output as its input
            else:
                assert node["input"] == item["program"][k - 1]["output"]
        if item["task_id"] == "stack":
            assert all(isinstance(branch, list) for branch in item["program"][-1]["output"])


def test_sequences_use_mubles_primitives_with_the_weight_read_at_pick_up(exported):
    seqs = sequences_of(exported)
    assert len(seqs) == 10
    for name, seq in seqs.items():
        assert problems(seq, SEQUENCE_READS) == [], name
        actions = [s["robot"]["action"][0] for s in seq["observations"]]
        assert actions[0] == "START" and set(actions[1:]) <= set(MUBLE_ACTIONS), name
        if seq["info"]["task"]["task"] == "query_weight":
            picks = [s for s in seq["observations"] if s["robot"]["action"][0] == "pick_up"]
            assert picks and all(s["robot"]["weight_measurement"] > 0 for s in picks)
            held = [next(o for o in s["objects"] if o["in_hand"]) for s in picks]
            assert all(o["weight"] is not None for o in held)  # the belief weight appears at the pick_up


def test_stack_targets_are_nested_as_mubles_task_builder_makes_them(exported):
    demo = read(SEQUENCES / "NS_AP_demo_000006" / "sequence.json")["info"]["task"]["target"]  # [[[2, 4]]]
    stacks = [s for s in sequences_of(exported).values() if s["info"]["task"]["task"] == "stack"]
    assert stacks
    for seq in stacks:
        target = seq["info"]["task"]["target"]
        assert len(target) == len(demo) == 1 and len(target[0]) == 1 and isinstance(target[0][0][0], int)


def test_ground_truth_steps_have_robot_bodies_and_masks(exported, small_dataset):
    scenes = {s.image.path: s for s in shopvrb2.load(small_dataset, "train")}
    for seq in sequences_of(exported).values():
        scene = scenes[seq["info"]["image_filename"]]
        for step in seq["observations_gt"]:
            robot = step["robot"]
            assert sorted(robot["robot_body"]) == [f"link{k}" for k in range(8)] and robot["gripper_body"]
            for mask in (robot["robot_mask"], robot["table_mask"]):
                assert mask["size"] == [scene.camera.height, scene.camera.width]
                assert mask_utils.area(mask) > 0
        start = seq["observations_gt"][0]["robot"]["robot_mask"]  # at START the robot poses as in the scene
        ours = scene.robot_mask.model_dump()
        overlap = mask_utils.iou([start], [ours], [False])[0][0]
        assert overlap > 0.9


def test_bbox_corners_are_object_aligned(exported, small_dataset):
    scenes = {s.image.path: s for s in shopvrb2.load(small_dataset, "train")}
    for seq in sequences_of(exported).values():
        scene = scenes[seq["info"]["image_filename"]]
        for record, obj in zip(scene.objects, seq["observations"][0]["objects"], strict=True):
            c = np.asarray(obj["bbox"])
            assert math.isclose(np.linalg.norm(c[0] - c[1]), record.bbox[0], abs_tol=1e-5)  # MuBlE's x edge
            assert math.isclose(np.linalg.norm(c[0] - c[3]), record.bbox[1], abs_tol=1e-5)  # its y edge
            assert math.isclose(np.linalg.norm(c[4] - c[0]), record.bbox[2], abs_tol=1e-5)


def test_frames_are_png_named_as_mubles_image_paths(exported):
    for name, seq in sequences_of(exported).items():
        for path in seq["image_paths"]:
            frame = exported / "sequences" / name / Path(path).name
            assert frame.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_export_lists_what_mubles_format_cannot_hold(exported):
    lines = [line for line in (exported / "stdout.txt").read_text().splitlines() if line.startswith("not expressible")]
    assert any("Panda gripper" in line for line in lines) and any("stiffness" in line for line in lines)


def test_an_unknown_export_format_is_one_line(small_dataset, tmp_path):
    out = cli("export", str(small_dataset), "--format", "lerobot", "--out", str(tmp_path / "x"))
    assert out.returncode == 2 and "--format" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_a_private_split_is_refused_without_include_private(small_dataset, tmp_path):
    refused = cli("export", str(small_dataset), "--split", "test", "--out", str(tmp_path / "x"))
    assert refused.returncode == 2 and "--include-private" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1 and not (tmp_path / "x").exists()
    allowed = cli("export", str(small_dataset), "--split", "test", "--include-private", "--out", str(tmp_path / "y"))
    assert allowed.returncode == 0, allowed.stderr
    instructions = read(tmp_path / "y" / "test_instructions.json")["instructions"]
    assert instructions and all(i["program"] for i in instructions)  # the withheld truth, filled in


# -- import -------------------------------------------------------------------------------------------

@pytest.mark.parametrize("source", [INPUT, INPUT / "NS_AP_demo_scenes.json", INPUT / "scenes",
                                    INPUT / "NS_AP_demo_instructions.json"],
                         ids=["dataset folder", "combined file", "per-scene folder", "instruction file"])
def test_every_layout_imports_with_its_instructions(source, tmp_path):
    manifest, notes = import_muble(source, tmp_path / "out")
    episodes = shopvrb2.load(tmp_path / "out", "demo")
    assert manifest.counts == {"demo": 10} and all(e.instruction and e.program for e in episodes)
    assert {e.family for e in episodes} >= {"stack", "pick_up_weight"}  # mapped from stack_simple, pick_up_lightest
    assert any("every MuBlE field comes back unchanged" in line for line in notes)


def test_several_instructions_per_scene_become_several_episodes(tmp_path):
    out = cli("import", str(INPUT / "scenes"), "--instructions", str(INSTRUCTIONS_81), "--out", str(tmp_path / "d"))
    assert out.returncode == 0, out.stderr
    episodes = shopvrb2.load(tmp_path / "d", "demo")
    assert len(episodes) == 81 and len({e.scene_id for e in episodes}) == 81
    texts = {(i["image_filename"], i["instruction"]) for i in read(INSTRUCTIONS_81)["instructions"]}
    assert {(e.image.path, e.instruction) for e in episodes} == texts


def test_an_instruction_without_its_scene_is_an_error_not_a_silent_drop(tmp_path):
    doc = read(INSTRUCTIONS_81)
    doc["instructions"][5]["image_filename"] = "NS_AP_demo_000042.png"
    bad = tmp_path / "x_instructions.json"
    bad.write_text(json.dumps(doc))
    out = cli("import", str(INPUT / "scenes"), "--instructions", str(bad), "--out", str(tmp_path / "d"))
    assert out.returncode == 2 and "instruction 5" in out.stderr and "NS_AP_demo_000042.png" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and not (tmp_path / "d").exists()


def test_two_scenes_with_one_image_name_are_an_error(tmp_path):
    folder = tmp_path / "scenes"
    folder.mkdir()
    for name in ("a.json", "b.json"):
        (folder / name).write_text((INPUT / "scenes" / "NS_AP_demo_000000.json").read_text())
    out = cli("import", str(folder), "--out", str(tmp_path / "d"))
    assert out.returncode == 2 and "NS_AP_demo_000000.png" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_a_sequence_file_alone_says_what_to_import(tmp_path):
    out = cli("import", str(SEQUENCES / "NS_AP_demo_000000" / "sequence.json"), "--out", str(tmp_path / "d"))
    assert out.returncode == 2 and "sequence.json" in out.stderr and "missing field" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("source,instructions", [(INPUT, None), (INPUT / "scenes", INSTRUCTIONS_81),
                                                 (DEMO / "demo_output" / "scene_generaion", None)],
                         ids=["demo input", "81 instructions", "generated scenes"])
def test_round_trip_muble_ours_muble_keeps_every_field(source, instructions, tmp_path):
    import_muble(source, tmp_path / "ours", instructions=instructions)
    export_muble(tmp_path / "ours", "demo", tmp_path / "back")
    scene_dir = source / "scenes" if (source / "scenes").is_dir() else source
    for original in scene_dir.glob("*.json"):
        back = read(tmp_path / "back" / "scenes" / original.name)
        assert field_differences(read(original), back) == [], original.name
        assert back["lamp_params"] == read(original)["lamp_params"]  # lamps and the Euler camera come back
        assert back["camera_params"]["rotation"] == read(original)["camera_params"]["rotation"]
    ins_file = instructions or next(iter(source.glob("*instructions*.json")), None)
    if ins_file is not None:
        back = {(i["image_filename"], i["instruction"]): i
                for i in read(tmp_path / "back" / "demo_instructions.json")["instructions"]}
        original = read(ins_file)["instructions"]
        assert len(back) == len(original)
        for item in original:  # template indices, MuBlE's family names and object-list inputs included
            assert field_differences(item, back[(item["image_filename"], item["instruction"])]) == []


def test_our_export_imports_back_unchanged(exported, small_dataset, tmp_path):
    import_muble(exported, tmp_path / "back")
    assert shopvrb2.load(tmp_path / "back", "train") == shopvrb2.load(small_dataset, "train")


# -- MuBlE's own code (from a checkout; CI has no network) ------------------------------------------

@pytest.fixture(scope="module")
def muble_code():
    from muble_harness import ENV, MubleCode, muble_checkout

    root = muble_checkout()
    if root is None:
        pytest.skip(f"no MuBlE checkout: set {ENV} to a clone of github.com/michaal94/MuBlE to run its code")
    return MubleCode(root)


def test_mubles_own_code_runs_its_demo_files(muble_code):
    """The harness is fair: MuBlE's own recorded sequences replay and pass its completion checks."""
    by_image = {i["image_filename"]: i for i in read(INPUT / "NS_AP_demo_instructions.json")["instructions"]}
    for path in (INPUT / "scenes").glob("*.json"):
        scene = read(path)
        muble_code.read_scene(scene)
        muble_code.run_instruction(by_image[scene["image_filename"]], scene, INPUT / "scenes")
    for path in SEQUENCES.glob("*/sequence.json"):
        seq = read(path)
        assert muble_code.replay(seq, by_image[seq["info"]["image_filename"]])


def test_mubles_own_code_reads_and_runs_the_export(exported, muble_code):
    scenes = {s["image_filename"]: s for s in read(exported / "train_scenes.json")["scenes"]}
    by_image = {i["image_filename"]: i for i in read(exported / "train_instructions.json")["instructions"]}
    for path in (exported / "scenes").glob("*.json"):
        muble_code.read_scene(read(path))
    for image, item in by_image.items():
        muble_code.run_instruction(item, scenes[image], exported / "scenes")
    for name, seq in sequences_of(exported).items():
        done = muble_code.replay(seq, by_image[seq["info"]["image_filename"]])
        if not seq["info"]["task"]["task"].startswith("query"):  # answers: MuBlE compares noisy readings exactly
            assert done, f"{name}: MuBlE's _check_task_completion says the task is not done"


def test_sequences_import_as_demonstrations_and_export_back_unchanged(tmp_path):
    out = cli("import", str(INPUT), "--sequences", str(SEQUENCES), "--out", str(tmp_path / "ours"))
    assert out.returncode == 0, out.stderr
    assert "2 sequences" in out.stdout and "arm_qpos" in out.stdout  # what MuBlE does not record, said
    assert "round trip of the sequences: every MuBlE field comes back unchanged" in out.stdout
    demos = load_sequences(tmp_path / "ours", "demo")
    stack = demos["NS_AP_demo_000006"]
    assert [k.action.primitive for k in stack] == ["START", "move", "approach", "close_gripper", "lift", "move",
                                                   "lower", "open_gripper"]
    weighing = demos["NS_AP_demo_000000"]
    assert weighing[-1].result.measured == "weight" and weighing[-1].result.value == 123.3  # read at pick_up
    export_muble(tmp_path / "ours", "demo", tmp_path / "back")
    for name in ("NS_AP_demo_000000", "NS_AP_demo_000006"):
        original = read(SEQUENCES / name / "sequence.json")
        back = read(tmp_path / "back" / "sequences" / name / "sequence.json")
        assert field_differences(original, back) == [], name


def test_a_sequence_of_an_unknown_episode_is_an_error(tmp_path):
    seq = read(SEQUENCES / "NS_AP_demo_000006" / "sequence.json")
    seq["info"]["instruction"] = "Juggle the bowls."
    (tmp_path / "seqs" / "x").mkdir(parents=True)
    (tmp_path / "seqs" / "x" / "sequence.json").write_text(json.dumps(seq))
    out = cli("import", str(INPUT), "--sequences", str(tmp_path / "seqs"), "--out", str(tmp_path / "d"))
    assert out.returncode == 2 and "Juggle the bowls." in out.stderr and not (tmp_path / "d").exists()
