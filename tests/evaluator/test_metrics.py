from __future__ import annotations

import pytest
from scipy.stats import binomtest

from shopvrb2.errors import InvalidInputError
from shopvrb2.evaluator.codes import CATEGORIES, ExitCode
from shopvrb2.evaluator.metrics import Summary, family_order, summarize, wilson_interval

OK = ExitCode.TASK_SUCCESS


def test_wilson_interval_known_values():
    # 8 of 10: the textbook Wilson interval is 0.4902–0.9433
    assert wilson_interval(8, 10) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    for k, n in [(0, 10), (1, 3), (44, 100), (100, 100), (439, 1000)]:
        expected = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        assert wilson_interval(k, n) == pytest.approx((expected.low, expected.high), abs=1e-12)
    assert wilson_interval(0, 7)[0] == 0.0 and wilson_interval(7, 7)[1] == 1.0
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_families_are_grouped_in_table_order(result):
    results = [
        result(0, "stack_order", OK),
        result(1, "my_family", ExitCode.TASK_FAILURE),
        result(2, "measure_weight_single", ExitCode.CORRECT_ANSWER),
        result(3, "measure_weight_single", ExitCode.INCORRECT_ANSWER),
        result(4, "stack_order", ExitCode.LOOP_DETECTED),
        result(5, "stack_order", OK),
    ]
    summary = summarize(results)
    assert family_order()[:10] == (
        "measure_weight_single",
        "measure_weight_multi",
        "pick_up_weight",
        "move_single",
        "remove",
        "move_weight",
        "stack",
        "stack_weight",
        "stack_three",
        "stack_order",
    )
    assert [f.family for f in summary.families] == ["measure_weight_single", "stack_order", "my_family"]
    single, order, mine = summary.families
    assert (single.n, single.successes, single.rate) == (2, 1, 0.5)
    assert (order.n, order.successes) == (3, 2) and order.rate == pytest.approx(2 / 3)
    assert (order.ci_low, order.ci_high) == pytest.approx(wilson_interval(2, 3))
    assert (mine.n, mine.successes) == (1, 0)
    assert (summary.overall.n, summary.overall.successes, summary.overall.rate) == (6, 3, 0.5)
    assert summary.family("stack") is None and summary.family("stack_order") == order


def test_code_and_category_distributions(result):
    codes = [
        OK,
        OK,
        ExitCode.CORRECT_ANSWER,
        ExitCode.TIMEOUT,
        ExitCode.EXECUTION_ERROR,
        ExitCode.AGENT_CRASH,
        ExitCode.AGENT_TIMEOUT,
        ExitCode.SCENE_INCONSISTENT,
    ]
    summary = summarize([result(k, "stack", c) for k, c in enumerate(codes)])
    assert [c.name for c in summary.codes] == [c.value for c in ExitCode]
    assert [c.name for c in summary.categories] == list(CATEGORIES)
    code = {c.name: c for c in summary.codes}
    assert code["task_success"].count == 2 and code["task_success"].share == 0.25
    assert code["physics_error"].count == 0 and code["physics_error"].share == 0.0
    category = {c.name: c.count for c in summary.categories}
    # timeout is counted with execution errors, both agent codes as agent errors (as in Table II's rows)
    assert category == {
        **dict.fromkeys(CATEGORIES, 0),
        "Task success": 2,
        "Correct answer": 1,
        "Execution error": 2,
        "Agent error": 2,
        "Scene inconsistent": 1,
    }
    assert sum(c.share for c in summary.codes) == pytest.approx(1.0)
    assert sum(c.share for c in summary.categories) == pytest.approx(1.0)


def test_unknown_or_contradicted_exit_code_is_refused(result):
    with pytest.raises(InvalidInputError, match="unknown exit code 'exploded'"):
        summarize([result(0, "stack", OK).model_copy(update={"code": "exploded"})])
    with pytest.raises(InvalidInputError, match="success=True contradicts exit code 'timeout'"):
        summarize([result(0, "stack", ExitCode.TIMEOUT).model_copy(update={"success": True})])


def test_efficiency_uses_successful_episodes(result):
    results = [
        result(0, "stack", OK, primitives=10, measurements=0, oracle_primitives=10, sim_seconds=10.0),
        result(1, "stack", OK, primitives=20, measurements=2, oracle_primitives=-1, sim_seconds=30.0),
        result(2, "stack", OK, primitives=30, measurements=4, oracle_primitives=15, sim_seconds=50.0),
        result(
            3,
            "stack",
            ExitCode.TIMEOUT,
            primitives=99,
            measurements=9,
            oracle_primitives=10,
            sim_seconds=900.0,
        ),
    ]
    eff = summarize(results).efficiency
    assert eff.episodes == 3
    assert (eff.median_primitives, eff.median_measurements, eff.median_sim_seconds) == (20, 2, 30.0)
    assert eff.median_oracle_ratio == pytest.approx(1.5)  # ratios 1.0 and 2.0; the unknown oracle is left out

    unknown = summarize([result(0, "stack", OK, oracle_primitives=-1)]).efficiency
    assert unknown.median_oracle_ratio is None and unknown.median_primitives == 10
    none = summarize([result(0, "stack", ExitCode.TASK_FAILURE)]).efficiency
    assert none.episodes == 0 and none.median_primitives is None and none.median_sim_seconds is None


def test_disturbed_episodes_are_summarized_apart(result):
    clean = [result(k, "stack", OK) for k in range(3)] + [result(3, "stack", ExitCode.TASK_FAILURE)]
    push = [
        result(10, "stack", OK, disturbance="push"),
        result(11, "remove", ExitCode.PHYSICS_ERROR, disturbance="push"),
    ]
    drop = [result(20, "stack", ExitCode.LOOP_DETECTED, disturbance="drop")]
    summary = summarize(push + clean + drop)
    assert summary.scope == "undisturbed"
    assert (summary.overall.n, summary.overall.successes) == (4, 3)
    assert list(summary.by_disturbance) == ["drop", "push"]
    pushed = summary.by_disturbance["push"]
    assert pushed.scope == "push" and (pushed.overall.n, pushed.overall.successes) == (2, 1)
    assert [f.family for f in pushed.families] == ["remove", "stack"]
    assert {c.name: c.count for c in pushed.categories}["Physics error"] == 1
    assert summary.by_disturbance["drop"].overall.rate == 0.0
    assert all(not s.by_disturbance for s in summary.by_disturbance.values())

    only_disturbed = summarize(push)
    assert only_disturbed.scope == "all" and only_disturbed.overall.n == 2
    assert list(only_disturbed.by_disturbance) == ["push"]
    assert summarize(clean).scope == "all" and summarize(clean).by_disturbance == {}


def test_summary_json_round_trip(result):
    summary = summarize([result(0, "stack", OK), result(1, "remove", ExitCode.TIMEOUT, disturbance="push")])
    assert Summary.model_validate_json(summary.to_json()) == summary


def test_empty_results_summarize_to_zeros():
    summary = summarize([])
    assert summary.overall.n == 0 and summary.families == () and summary.efficiency.episodes == 0
    assert sum(c.count for c in summary.codes) == 0
