"""Room on a table part: the layout test and the primitives agree on a full half and on one with a gap,
and the generator never poses a move to a half that has no room."""

import pytest

from shopvrb2.records import Action
from shopvrb2.sim.layouts import hand_built_scene
from shopvrb2.sim.primitives import execute
from shopvrb2.sim.room import layout_footprints, move_finds_spots, table_part_has_room
from shopvrb2.sim.sensors import ScaleNoise
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import build_world

CROWD = ["thermos1", "thermos2", "glass1", "glass2", "glass4", "glass5", "mug1", "mug2", "mug3", "wine_glass1",
         "wine_glass2", "wine_glass3"]
MATERIAL = {"thermos1": "metal", "thermos2": "metal", "mug1": "ceramic", "mug2": "ceramic", "mug3": "ceramic"}


@pytest.fixture(scope="module")
def sim():
    return Simulation(build_world("shop-vrb2"), scale_noise=ScaleNoise())


def _left_half_with(count: int):
    """A can on the right half and ``count`` objects on a grid 11 cm apart over the left half."""
    grid = [(0.34 + 0.11 * i, -0.09 - 0.11 * j) for j in range(3) for i in range(4)][:count]
    objects = [dict(model="soda_can", material="metal", weight_g=120.0, xy=(0.5, 0.15))]
    objects += [dict(model=m, material=MATERIAL.get(m, "glass"), weight_g=150.0, xy=xy) for m, xy in zip(CROWD[:count], grid, strict=True)]
    return hand_built_scene(objects)


def _outlines(sim):
    return layout_footprints(sim.world, sim.data, sim.slots)


def test_a_full_half_has_no_room_by_either_test_and_move_finds_no_spot(sim):
    sim.reset(_left_half_with(12), seed=1)
    assert not table_part_has_room(_outlines(sim), [0], "left")
    sim.reset(_left_half_with(12), seed=1)
    assert not move_finds_spots(sim, [0], "left")
    sim.reset(_left_half_with(12), seed=1)
    for primitive in ("approach", "close_gripper", "lift"):
        assert execute(sim, Action(primitive=primitive, target=0)).success
    assert execute(sim, Action(primitive="move", side="left")).reason == "unreachable"


def test_a_half_with_a_gap_has_room_and_the_can_is_put_there(sim):
    sim.reset(_left_half_with(6), seed=1)
    assert table_part_has_room(_outlines(sim), [0], "left")
    assert move_finds_spots(sim, [0], "left")
    assert sim.held_object() is None and sim.pose(0)[0][1] < 0  # carried over and put down


def test_room_is_asked_of_each_object_in_turn(sim):
    """Two cans into a half with room for one: the second has nowhere to go once the first stands there."""
    scene = _left_half_with(10)
    second = scene.objects[0].model_copy(update={"index": 11, "position": (0.45, 0.25, 0.0005)})
    sim.reset(scene.model_copy(update={"objects": [*scene.objects, second]}), seed=1)
    assert table_part_has_room(_outlines(sim), [0], "left") and table_part_has_room(_outlines(sim), [11], "left")
    assert not table_part_has_room(_outlines(sim), [0, 11], "left")


def test_the_generator_redraws_a_move_whose_half_has_no_room(monkeypatch):
    from shopvrb2.generators import scenes
    from shopvrb2.generators.config import SceneSettings
    from shopvrb2.generators.templates import builtin_templates

    asked = []

    def no_room_the_first_time(sim, targets, side):
        asked.append((targets, side))
        return len(asked) > 1

    monkeypatch.setattr(scenes, "table_part_has_room", lambda footprints, targets, side: False)
    monkeypatch.setattr(scenes, "move_finds_spots", no_room_the_first_time)
    template = next(t for t in builtin_templates() if t.family == "move_single")
    generator = scenes.SceneGenerator("shop-vrb2", SceneSettings(width=160, height=120))
    try:
        scene = generator.make(3, 12, "test", template)
    finally:
        generator.close()
    assert len(asked) == 2 and scene.goal.startswith("move_to[") and scene.instruction_resamples >= 1
    assert asked[1] == (scene.target, scene.goal[len("move_to["):-1])
