from __future__ import annotations

import io
import re
from html.parser import HTMLParser

import pytest
from rich.console import Console

from shopvrb2.evaluator.codes import ExitCode
from shopvrb2.evaluator.metrics import summarize
from shopvrb2.evaluator.report import print_tables, write_html_report


@pytest.fixture
def results(result):
    return [
        result(0, "measure_weight_single", ExitCode.CORRECT_ANSWER, oracle_primitives=5, primitives=5),
        result(1, "measure_weight_single", ExitCode.CORRECT_ANSWER, oracle_primitives=5, primitives=6),
        result(2, "measure_weight_single", ExitCode.INCORRECT_ANSWER, detail="answered 120 g, truth 80 g"),
        result(3, "stack", ExitCode.TASK_SUCCESS, oracle_primitives=10, primitives=12),
        result(4, "stack", ExitCode.LOOP_DETECTED, detail="approach(2) repeated"),
        result(5, "stack", ExitCode.TASK_SUCCESS, disturbance="push"),
        result(6, "stack", ExitCode.PHYSICS_ERROR, disturbance="push"),
    ]


def _printed(summary) -> str:
    console = Console(file=io.StringIO(), width=200, record=True, color_system=None)
    print_tables(summary, console)
    return console.export_text()


def test_tables_print_the_numbers(results):
    text = _printed(summarize(results[:5]))
    assert "Success [%] — all episodes" in text
    # measure_weight_single: 2 of 3 → 66.7 %, Wilson 20.8–93.9; overall 3 of 5 → 60.0 %, 23.1–88.2
    assert re.search(r"measure_weight_single\s+│\s+3\s+│\s+66\.7\s+│\s+20\.8–93\.9", text)
    assert re.search(r"Overall\s+│\s+5\s+│\s+60\.0\s+│\s+23\.1–88\.2", text)
    assert re.search(r"Correct answer\s+│\s+2\s+│\s+40\.0", text)
    assert re.search(r"Loop detected\s+│\s+1\s+│\s+20\.0", text)
    assert re.search(r"Physics error\s+│\s+0\s+│\s+0\.0", text)
    assert "median over 3 successful episodes): primitives 6 (1.20× the oracle)" in text
    assert "Robustness" not in text


def test_robustness_tables_when_disturbed(results):
    text = _printed(summarize(results))
    assert "Success [%] — undisturbed episodes" in text
    assert "Robustness: success [%] per disturbance" in text
    assert re.search(r"stack\s+│\s+50\.0\s+│\s+50\.0", text)  # undisturbed 1/2, push 1/2
    assert re.search(r"measure_weight_single\s+│\s+66\.7\s+│\s+–", text)  # not run under push
    assert re.search(r"Physics error\s+│\s+0\.0\s+│\s+50\.0", text)
    assert "[push] Efficiency" in text


class _Structure(HTMLParser):
    """Collects the open/close tag balance and the text of every table cell."""

    def __init__(self):
        super().__init__()
        self.stack: list[str] = []
        self.cells: list[str] = []
        self.svgs = 0

    def handle_starttag(self, tag, attrs):
        self.svgs += tag == "svg"
        if tag != "meta":  # the template's only void element
            self.stack.append(tag)
        if tag in ("td", "th"):
            self.cells.append("")

    def handle_startendtag(self, tag, attrs):
        self.svgs += tag == "svg"

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1] == tag, (
            f"</{tag}> closes <{self.stack[-1] if self.stack else None}>"
        )
        self.stack.pop()

    def handle_data(self, data):
        if self.stack and self.stack[-1] in ("td", "th"):
            self.cells[-1] += data


def test_html_report(metadata, results, tmp_path):
    path = tmp_path / "report" / "report.html"
    summary = summarize(results)
    assert write_html_report(summary, results, metadata(agent_version="1.2"), path) == path
    html = path.read_text(encoding="utf-8")
    assert [p.name for p in path.parent.iterdir()] == ["report.html"]  # no temporary file left behind
    parser = _Structure()
    parser.feed(html)
    assert parser.stack == []
    assert parser.svgs == 2  # family success plot and outcome plot, inline
    for needle in (
        "measure_weight_single",
        "stack",
        "66.7",
        "20.8–93.9",
        "Robustness",
        "push",
        "oracle 1.2",
        "answered 120 g, truth 80 g",
        "SHOP_VRB2_test_000004",
    ):
        assert needle in html
    assert {"Overall", "Loop detected", "loop_detected", "LOOP_ERROR"} <= set(parser.cells)
    # the plots keep their text as text: family and category names are inside the SVGs
    plots = re.findall(r"<svg.*?</svg>", html, flags=re.S)
    assert "measure_weight_single" in plots[0] and "undisturbed" in plots[0]
    assert "Scene inconsistent" in plots[1]
    assert not re.search(r"<(script|link|img)\b|\bsrc=", html)  # self-contained
    # deterministic: the same inputs give the same bytes
    write_html_report(summary, results, metadata(agent_version="1.2"), tmp_path / "again.html")
    assert (tmp_path / "again.html").read_bytes() == path.read_bytes()
