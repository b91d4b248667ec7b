"""The prior reference agent: fitted on the train split, it predicts hidden properties from appearance and
never measures; it declares only the program and planner grants, and its grant carries no ground truth."""

from shopvrb2.baselines.prior import PriorAgent, fit_prior, granted_program, prepare_model
from shopvrb2.evaluator.codes import ExitCode
from shopvrb2.evaluator.loading import load_agent_factory
from shopvrb2.evaluator.runner import Budgets, InProcessAgent, episode_info, run_episode
from shopvrb2.io.dataset import load_episodes
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import build_world


def test_the_prior_declares_its_grants_and_is_registered():
    assert PriorAgent.grants == ("program", "attributes", "planner")
    assert load_agent_factory("prior") is not None


def test_the_program_grant_holds_no_answer_and_no_hidden_property(small_dataset):
    scene = load_episodes(small_dataset, "train", images=False)[0]
    episode = episode_info(scene, "state", 0, Budgets(), grants=PriorAgent.grants)
    program, graph, looks = granted_program(episode)
    assert [n.type for n in program] == [n.type for n in scene.program]
    assert all(not n.output and not n.values for n in program), "no node carries its ground-truth output"
    assert all(g.weight_g is None and g.stiffness is None for g in graph)
    assert not any(hasattr(look, "weight_g") for look in looks)


def test_the_prior_fits_on_train_and_predicts_from_looks(small_dataset):
    scenes = load_episodes(small_dataset, "train", images=False)
    model = fit_prior(scenes)
    o = scenes[0].objects[0]
    weight, stiffness = model.predict(o)
    assert 1.0 < weight < 3000.0 and 100.0 < stiffness < 2e5
    heavier = o.model_copy(update={"weight_g": o.weight_g * 10, "stiffness": o.stiffness * 10})
    assert model.predict(heavier) == (weight, stiffness), "a prediction reads appearance, never the truth"


def test_the_prior_acts_without_measuring(small_dataset):
    prepare_model(small_dataset)
    sim = Simulation(build_world("shop-vrb2"))
    episodes = {s.family: s for s in load_episodes(small_dataset, "train", images=False)}
    for family in ("measure_weight_single", "pick_up_weight"):
        result, log = run_episode(sim, episodes[family], InProcessAgent(PriorAgent()), track="state", seed=1,
                                  grants=PriorAgent.grants)
        assert result.measurements == 0 and not any(e.action.primitive in ("weigh", "squeeze") for e in log)
        assert ExitCode(result.code) in (ExitCode.CORRECT_ANSWER, ExitCode.INCORRECT_ANSWER, ExitCode.TASK_SUCCESS,
                                         ExitCode.TASK_FAILURE), result.detail
