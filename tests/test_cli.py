"""The command line as a user runs it: real subprocesses, one-line errors with exit code 2."""

import subprocess
import sys

import pytest


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "shopvrb2.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_importing_shopvrb2_prints_nothing():
    out = subprocess.run([sys.executable, "-c", "import shopvrb2, shopvrb2.world.assembly, robosuite"],
                         capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout == "" and out.stderr == ""


@pytest.mark.parametrize("args, message", [
    (["generate", "--dataset", "shop-vrb3"], "object set 'shop-vrb3' is not registered. Did you mean 'shop-vrb2'?"),
    (["generate", "--scenes", "0"], "scenes"),
    (["generate", "--scenes", "-4"], "greater than 0"),
    (["generate", "--resolution", "big"], "WIDTHxHEIGHT"),
    (["generate", "--split-ratios", "1:1"], "TRAIN:VAL:TEST"),
    (["info", "/nonexistent/folder"], "no manifest.json"),
    (["generate", "--weights", "heavy"], "unknown profile 'heavy'; use one of default, muble"),
])
def test_bad_input_is_one_line_and_exit_code_2(args, message):
    out = run(*args)
    assert out.returncode == 2, out.stderr
    assert message in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_an_output_folder_with_other_files_is_refused_and_left_alone(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    out = run("generate", "--scenes", "2", "--out", str(tmp_path))
    assert out.returncode == 2 and "already holds other files (notes.txt)" in out.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_the_prior_on_a_dataset_without_train_scenes_is_refused_in_one_line(tmp_path):
    data = tmp_path / "test-only"
    assert run("generate", "--scenes", "1", "--split-ratios", "0:0:1", "--no-sequences", "--resolution", "160x120",
               "--workers", "0", "--out", str(data)).returncode == 0
    out = run("evaluate", "prior", "--data", str(data), "--workers", "0", "--out", str(tmp_path / "results"))
    assert out.returncode == 2 and "has no train scenes" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_a_resolution_too_small_to_see_the_objects_is_named_as_the_cause(tmp_path):
    """At 64x48 few placements show every object over 50 pixels: seed 4's scene 0 finds none in 200 (seeds 0-3
    find one in 76-146)."""
    out = run("generate", "--scenes", "1", "--split-ratios", "0:0:1", "--no-sequences", "--resolution", "64x48",
              "--seed", "4", "--workers", "0", "--out", str(tmp_path / "tiny"))
    assert out.returncode == 2 and "pixels at 64x48. Fix: raise --resolution" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_a_rerun_with_other_settings_is_refused(small_dataset):
    out = run("generate", "--scenes", "12", "--shard-size", "4", "--seed", "8", "--out", str(small_dataset))
    assert out.returncode == 2 and "seed" in out.stderr and "differ" in out.stderr


def test_the_manifest_and_the_card_record_the_weight_profile(small_dataset):
    import json

    manifest = json.loads((small_dataset / "manifest.json").read_text())
    assert manifest["weight_profile"] == manifest["settings"]["scene"]["weight_profile"] == "default"
    assert "weight profile `default`" in (small_dataset / "README.md").read_text()


def test_info_and_show(small_dataset, tmp_path):
    out = run("info", str(small_dataset))
    assert out.returncode == 0 and "12 scenes" in out.stdout and "weights (g)" in out.stdout
    js = run("info", str(small_dataset), "--format", "json")
    assert '"objects_per_scene"' in js.stdout
    png = tmp_path / "k.png"
    shown = run("show", str(small_dataset), "--scene", "2", "--out", str(png))
    assert shown.returncode == 0 and png.read_bytes()[:4] == b"\x89PNG"
    assert "program: scene → filter_" in shown.stdout.replace("\n", " ") and "[" in shown.stdout  # values shown


def test_doctor_renders_a_frame(tmp_path):
    frame = tmp_path / "frame.png"
    out = run("doctor", "--frame", str(frame))
    assert out.returncode == 0, out.stdout
    assert "render" in out.stdout and frame.exists()


def test_help_teaches_with_examples():
    out = run("generate", "--help")
    assert out.returncode == 0 and "Examples" in out.stdout and "--scenes" in out.stdout


def test_export_then_import_gives_an_equivalent_dataset(small_dataset, tmp_path):
    import shopvrb2

    exported = run("export", str(small_dataset), "--split", "train", "--out", str(tmp_path / "muble"))
    assert exported.returncode == 0, exported.stderr
    assert (tmp_path / "muble" / "train_scenes.json").exists() and list((tmp_path / "muble" / "images").glob("*.png"))
    import json

    instructions = json.loads((tmp_path / "muble" / "train_instructions.json").read_text())["instructions"]
    assert len(instructions) == 10 and {"type", "input", "input_value", "output"} <= set(instructions[0]["program"][0])
    imported = run("import", str(tmp_path / "muble" / "train_scenes.json"), "--out", str(tmp_path / "back"))
    assert imported.returncode == 0, imported.stderr
    assert shopvrb2.load(tmp_path / "back", "train") == shopvrb2.load(small_dataset, "train")


def test_importing_a_broken_muble_file_is_one_line(tmp_path):
    bad = tmp_path / "scenes.json"
    bad.write_text('{"info": {}, "scenes": [{"split": "train"}]}')
    out = run("import", str(bad), "--out", str(tmp_path / "x"))
    assert out.returncode == 2 and "scenes.json" in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()


def test_muble_instruction_files_round_trip(small_dataset, tmp_path):
    import shopvrb2
    from shopvrb2.io.convert import export_muble
    from shopvrb2.io.muble import read_instructions

    export_muble(small_dataset, "train", tmp_path)
    tasks = {i.image_index: i.task for i in read_instructions(tmp_path / "train_instructions.json")}
    for scene in shopvrb2.load(small_dataset, "train"):
        task = tasks[scene.index]
        assert task["program"] == scene.program and task["instruction"] == scene.instruction
        assert (task["answer"], task["goal"], task["target"]) == (scene.answer, scene.goal, scene.target)
