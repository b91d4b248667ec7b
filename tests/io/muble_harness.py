"""Run MuBlE's own pure-Python code on MuBlE-format files, with Blender and the robosuite simulator stubbed.

Needs a checkout of https://github.com/michaal94/MuBlE (its path in ``SHOPVRB2_MUBLE_SRC``). Nothing of
MuBlE's is copied here: its modules are imported from the checkout. What runs, per file kind:

* scene: ``environment.renderer.BlenderRenderer.init_scene`` (``bpy`` a mock; object properties from MuBlE's
  ``scene_generation/data/object_properties_ns_ap.json``) and ``environment.scene_parser.SceneParser.parse_scene``;
* instruction: ``model.instruction_inference.InstructionGTLoader.get_program``, then
  ``model.program_executor.ProgramExecutor.execute`` on the scene's objects, and the per-scene file lookup of
  ``demo_sequence_generation.py`` (``scenes/<image stem>.json``);
* sequence: every recorded step through ``environment.actions.ActionExecutor.set_action`` and ``step``, the
  planner ``model.action_planner.ActionGTPlanner.get_action_sequence`` on the program executor's action, and
  at the end ``model.inference.InferenceTool._check_task_completion`` (or ``_check_answer`` for a query).
"""

from __future__ import annotations

import contextlib
import copy
import importlib
import json
import os
import sys
import types
from pathlib import Path
from unittest import mock

import numpy as np

ENV = "SHOPVRB2_MUBLE_SRC"


def muble_checkout() -> Path | None:
    """The MuBlE checkout named by ``SHOPVRB2_MUBLE_SRC``, if it is one."""
    path = os.environ.get(ENV)
    if path and (Path(path) / "environment" / "actions.py").is_file():
        return Path(path)
    return None


class _StubEnv:
    """What ActionExecutor._move touches of the environment: debug markers in the model."""

    def __init__(self) -> None:
        model = types.SimpleNamespace(body_pos=np.zeros((1, 3)), body_quat=np.zeros((1, 4)))
        self.sim = types.SimpleNamespace(model=model)
        self.debug_objs = [types.SimpleNamespace(name="a"), types.SimpleNamespace(name="b")]
        self.debug_obj_body_id = {"a": 0, "b": 0}


class MubleCode:
    """MuBlE's modules, imported from a checkout with ``bpy``, ``mathutils`` and the robosuite env stubbed."""

    def __init__(self, root: Path) -> None:
        self.root = root
        stubs = {name: mock.MagicMock() for name in ("bpy", "bpy_extras", "mathutils", "mathutils.bvhtree")}
        tabletop = types.ModuleType("environment.tabletop_env")
        tabletop.TabletopEnv = object
        stubs["environment.tabletop_env"] = tabletop
        import robosuite
        import robosuite.utils.transform_utils  # noqa: F401  (the real one: MuBlE's executor does its maths with it)

        for name in [m for m in sys.modules if m.split(".")[0] in ("environment", "model", "utils", "scene_generation")]:
            sys.modules.pop(name)  # MuBlE's top-level packages, from an earlier checkout
        with mock.patch.dict(sys.modules, stubs), mock.patch.object(sys, "path", [str(root), *sys.path]), \
                mock.patch.object(robosuite, "load_controller_config", create=True, new=lambda *a, **k: None):
            self.actions = importlib.import_module("environment.actions")
            self.scene_parser = importlib.import_module("environment.scene_parser")
            self.renderer = importlib.import_module("environment.renderer")
            self.planner = importlib.import_module("model.action_planner")
            self.program = importlib.import_module("model.program_executor")
            self.instruction = importlib.import_module("model.instruction_inference")
            self.inference = importlib.import_module("model.inference")
        props = root / "scene_generation" / "data" / "object_properties_ns_ap.json"
        self.object_properties = json.loads(props.read_text())

    # -- scenes -----------------------------------------------------------------------------------

    def read_scene(self, scene: dict) -> None:
        """BlenderRenderer.init_scene and SceneParser.parse_scene on one scene dict (raises on a problem)."""
        renderer = object.__new__(self.renderer.BlenderRenderer)
        renderer.object_properties = self.object_properties
        renderer.color_name_to_rgba = mock.MagicMock()
        renderer.shape_dir = "shapes"
        with mock.patch.object(self.renderer, "utils", mock.MagicMock()):  # Blender material helpers
            renderer.init_scene(scene)
        parsed = self.scene_parser.SceneParser().parse_scene(scene)
        assert len(parsed) == len(scene["objects"])

    # -- instructions -----------------------------------------------------------------------------

    def run_instruction(self, instruction: dict, scene: dict, scenes_dir: Path) -> int:
        """Program loading and one ProgramExecutor pass on the scene (GT attributes, weights unknown); the
        per-scene file lookup of demo_sequence_generation.py. Returns the executor's status."""
        stem = os.path.splitext(instruction["image_filename"])[0]
        if not (scenes_dir / f"{stem}.json").is_file():
            raise FileNotFoundError(f"{scenes_dir / (stem + '.json')} (demo_sequence_generation.py main)")
        program = self.instruction.InstructionGTLoader().get_program(instruction)
        graph = self._graph(scene["objects"])
        return self.program.ProgramExecutor().execute(graph, program)["STATUS"]

    @staticmethod
    def _graph(objects: list[dict]) -> list[dict]:
        graph = []
        for o in objects:
            node = copy.deepcopy(o)
            node.setdefault("pos", np.asarray(o["3d_coords"], dtype=float))
            node["pos"] = np.asarray(node["pos"], dtype=float)
            if isinstance(node.get("bbox"), list):
                node["bbox"] = np.asarray(node["bbox"], dtype=float)
            if "ori" in node:
                node["ori"] = np.asarray(node["ori"], dtype=float)
            for flag in ("in_hand", "raised", "approached", "gripper_over"):
                node.setdefault(flag, False)
            graph.append(node)
        return graph

    # -- sequences --------------------------------------------------------------------------------

    def replay(self, sequence: dict, instruction: dict | None = None) -> bool:
        """Every recorded primitive through ActionExecutor (set_action + one step), the planner on the
        program executor's action before each, and MuBlE's completion check at the end. Raises on an error
        in MuBlE's code; returns what the completion (or answer) check says."""
        executor = self.actions.ActionExecutor(env=_StubEnv())
        steps = sequence["observations"]
        program = self.instruction.InstructionGTLoader().get_program(instruction) if instruction else None
        for before, after in zip(steps, steps[1:], strict=False):
            graph = self._graph(before["objects"])
            robot = before["robot"]
            obs = {"robot0_eef_pos": np.asarray(robot["pos"], dtype=float),
                   "robot0_eef_quat": np.asarray(robot["ori"], dtype=float),
                   "gripper_closed": np.asarray(robot["gripper_closed"]),
                   "gripper_action": np.asarray(robot["gripper_action"]),
                   "weight_measurement": np.asarray(robot["weight_measurement"])}
            if program is not None:
                out = self.program.ProgramExecutor().execute(graph, program)
                if out["STATUS"] in (self.program.ProgramStatus.ACTION, self.program.ProgramStatus.FINAL_ACTION):
                    self.planner.ActionGTPlanner().get_action_sequence(out["ACTION"], graph)
            name, target = after["robot"]["action"]
            executor.set_action(name, target, obs, graph)
            with contextlib.redirect_stdout(None):
                executor.step(obs)
        tool = object.__new__(self.inference.InferenceTool)
        tool.scene_graph_gt = self._graph(sequence["observations_gt"][-1]["objects"])
        final = sequence["observations_gt"][-1]["robot"]
        task = sequence["info"]["task"]
        if task["task"].startswith("query"):
            tool.instruction = instruction or {"program": [{"output": task["target"][0]}]}
            answer = [o["weight"] for o in sequence["observations"][-1]["objects"] if o["weight"] is not None]
            return tool._check_answer(answer)
        with contextlib.redirect_stdout(None):
            return bool(tool._check_task_completion(task, {"weight_measurement": final["weight_measurement"]}))
