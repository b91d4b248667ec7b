"""The calibrated squeeze: it reads the contact spring MuJoCo applies (not a number in a record), on side
and rim grasps of light and heavy objects, and the spring's formula is the simulator's own."""

import mujoco
import numpy as np
import pytest

from shopvrb2.records import Action
from shopvrb2.sim.checks import STIFFNESS_TOLERANCE
from shopvrb2.sim.layouts import hand_built_scene
from shopvrb2.sim.primitives import execute
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import build_world
from shopvrb2.world.staging import FINGER_INVERSE_WEIGHT, applied_stiffness


@pytest.fixture(scope="module")
def sim():
    return Simulation(build_world("shop-vrb2"))


def squeeze(sim, model, material, grams, stiffness, size=None):
    sim.reset(hand_built_scene([dict(model=model, material=material, weight_g=grams, xy=(0.5, 0.1),
                                     stiffness=stiffness, size=size)]), seed=4)
    for primitive in ("move", "approach"):
        assert execute(sim, Action(primitive=primitive, target=0)).success
    result = execute(sim, Action(primitive="squeeze", target=0))
    assert result.success, result.reason
    return result.value, sim


@pytest.mark.parametrize(("model", "material", "grams", "stiffness", "kind"), [
    ("soda_can", "rubber", 40.0, 1500.0, "side"), ("thermos2", "metal", 400.0, 40000.0, "side"),
    ("mug3", "ceramic", 240.0, 25000.0, "rim"), ("wine_glass2", "glass", 60.0, 34000.0, "rim")])
def test_squeeze_reads_the_applied_spring(sim, model, material, grams, stiffness, kind):
    value, sim = squeeze(sim, model, material, grams, stiffness)
    truth = applied_stiffness(stiffness, grams / 1000.0)
    assert sim.grasps[0].kind == kind
    assert abs(value - truth) <= STIFFNESS_TOLERANCE * truth, (value, truth)


@pytest.mark.parametrize(("model", "material", "grams", "stiffness", "kind"), [
    ("mug1", "ceramic", 50.0, 10000.0, "rim"), ("glass3", "plastic", 60.0, 2400.0, "side")])
def test_a_small_vessel_is_squeezed_on_one_wall_segment_and_held(sim, model, material, grams, stiffness, kind):
    """On a small rim or a narrow glass a flat pad pressed two or three of the wall's segments, springs in
    parallel, and read about twice the spring; the crowned pad presses one. The soft narrow glass is then
    held at its grasp's gentler force: at 40 N the pads went through its wall."""
    value, sim = squeeze(sim, model, material, grams, stiffness, size="small")
    truth = applied_stiffness(stiffness, grams / 1000.0)
    assert sim.grasps[0].kind == kind
    assert abs(value - truth) <= STIFFNESS_TOLERANCE * truth, (value, truth)
    for primitive in ("close_gripper", "lift"):
        result = execute(sim, Action(primitive=primitive, target=0))
        assert result.success, (primitive, result.reason)


def test_squeeze_waits_for_a_finger_still_creeping_to_a_thin_rim(sim):
    """Under the light grip force the second finger can still be short of a wine glass's thin rim when the
    fingers first move slower than their stop speed; the squeeze reads only once both pads touch. In this
    test-split scene (seed 1453989620, scene 175) the 152 g wine glass read 73 % soft before, and the
    oracle picked the wrong glass."""
    from shopvrb2.generators.config import SceneSettings
    from shopvrb2.generators.demonstrations import demonstrate
    from shopvrb2.generators.scenes import SceneGenerator
    from shopvrb2.generators.templates import builtin_templates

    template = next(t for t in builtin_templates(("stiffness",)) if t.family == "pick_up_stiffness")
    generator = SceneGenerator("shop-vrb2", SceneSettings(width=160, height=120))
    scene = generator.make(175, 1453989620, "test", template)
    demo = demonstrate(Simulation(generator.world), scene, seed=175)
    readings = {k.action.target: k.result.value for k in demo.keyframes if k.result.measured == "stiffness"}
    assert len(readings) >= 2
    for index, value in readings.items():
        o = scene.objects[index]
        truth = applied_stiffness(o.stiffness, o.weight_g / 1000.0)
        assert abs(value - truth) <= STIFFNESS_TOLERANCE * truth, (o.model, value, truth)
    assert demo.success, demo.outcome


def test_a_rigid_reference_reads_the_capped_spring(sim):
    """A light can asked for 1e6 N/m gets the capped spring; the squeeze reads that, so the fingers add
    no compliance of their own that an estimate would have to calibrate away. The squeeze reads each level
    once the fingers move slower than 1 mm/s; on this stiffest spring (0.8 mm of closure) the creep left
    costs up to 4 % (it stands on a foot now and settles a little later); held 30 control steps it reads
    the spring within 0.1 %."""
    value, _ = squeeze(sim, "soda_can", "metal", 20.0, 1.0e6)
    truth = applied_stiffness(1.0e6, 0.02)
    assert truth < 1.0e6 and abs(value - truth) <= 0.05 * truth, (value, truth)


def test_contact_spring_is_what_mujoco_applies(sim):
    """At rest a finger contact's normal force over its penetration is the recorded stiffness: MuJoCo's
    regulariser uses the pad's and the object's body_invweight0 (set for the staged mass)."""
    value, sim = squeeze(sim, "soda_can", "plastic", 150.0, 6000.0)
    m, d = sim.model, sim.data
    pads = {int(g) for f in sim.robot.finger_geoms for g in f if m.geom(g).name.endswith("_pad_collision")}
    assert all(abs(m.body_invweight0[m.geom_bodyid[g], 0] - FINGER_INVERSE_WEIGHT) < 0.002 for g in pads)
    body = sim.world.slots[sim.slots[0]].body
    assert m.body_invweight0[body, 0] == pytest.approx(1.0 / 0.15)
    springs = []
    for i in range(d.ncon):
        c = d.contact[i]
        if {c.geom1, c.geom2} & pads:
            force = np.zeros(6)
            mujoco.mj_contactForce(m, d, i, force)
            springs.append(force[0] / -c.dist)
    assert len(springs) == 2, "one contact per pad"
    assert np.allclose(springs, 6000.0, rtol=0.05), springs
