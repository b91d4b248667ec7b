from __future__ import annotations

import hashlib
import json
import re
import shutil
import subprocess
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey
from factories import submission_metadata

from shopvrb2.errors import InvalidInputError
from shopvrb2.evaluator.codes import CATEGORIES, ExitCode
from shopvrb2.evaluator.leaderboard import load_entry, rank_entries, render_leaderboard
from shopvrb2.evaluator.signing import PROTOCOL_VERSION, sign_submission
from shopvrb2.io.shards import write_shard
from shopvrb2.records import ActionLogEntry, EpisodeResult

ORGANISER = Ed25519PrivateKey.generate()
PUBLIC = ORGANISER.public_key()

FAMILIES = ("measure_weight_single", "stack", "stack_order")


def _chromium() -> str:
    for name in ("chromium-headless-shell", "chromium", "chromium-browser"):
        if found := shutil.which(name):
            return found
    for path in ("/usr/lib/chromium/chromium-headless-shell", "/usr/lib/chromium/chromium"):
        if Path(path).exists():
            return path
    pytest.fail(
        "no headless Chromium found: install the Debian package chromium-headless-shell (scripts/setup.sh)"
    )


def _dump_dom(page: Path, tmp_path: Path) -> str:
    run = subprocess.run(
        [
            _chromium(),
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            f"--user-data-dir={tmp_path / 'profile'}",
            "--dump-dom",
            page.resolve().as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    return run.stdout


def _submission(
    folder: Path, agent: str, results: list[EpisodeResult], verify: bool, version: str = "1.0"
) -> Path:
    folder.mkdir(parents=True)
    metadata = submission_metadata(agent=agent, agent_version=version, commit=f"{agent}0123456789abcdef",
                                   episodes=len(results))
    (folder / "metadata.json").write_text(metadata.model_dump_json(indent=2))
    write_shard(folder / "results.parquet", results, EpisodeResult)
    write_shard(folder / "actions.parquet", [], ActionLogEntry)
    if verify:
        sign_submission(folder, ORGANISER, kind="evaluated")
    return folder


def _entry(folder: Path, **kw):
    return load_entry(folder, public_key=PUBLIC, **kw)


def _results(result, successes: int, n: int) -> list[EpisodeResult]:
    return [
        result(
            k, FAMILIES[k % len(FAMILIES)], ExitCode.TASK_SUCCESS if k < successes else ExitCode.LOOP_DETECTED
        )
        for k in range(n)
    ]


@pytest.fixture
def submissions(tmp_path, result):
    """Three submissions: 'alpha' 8/10 signed, 'beta' 16/20 unsigned (same rate, more episodes),
    'gamma' 3/10 signed."""
    root = tmp_path / "submissions"
    return [
        _submission(root / "alpha", "alpha", _results(result, 8, 10), verify=True),
        _submission(root / "beta", "beta", _results(result, 16, 20), verify=False),
        _submission(root / "gamma", "gamma", _results(result, 3, 10), verify=True),
    ]


def test_load_entry_recomputes_from_rows(submissions):
    alpha = submissions[0]
    # a claimed summary is never read
    (alpha / "summary.json").write_text(json.dumps({"overall": {"rate": 1.0}}))
    entry = _entry(alpha)
    assert entry.name == "alpha" and entry.verified and entry.ranked
    assert (entry.summary.overall.n, entry.summary.overall.successes) == (10, 8)
    assert [f.family for f in entry.summary.families] == list(FAMILIES)
    assert _entry(alpha, name="alpha (rerun)").name == "alpha (rerun)"
    # only verified entries are ranked: the unsigned beta comes after them despite its rate and size
    assert [e.name for e in rank_entries([_entry(s) for s in submissions])] == ["alpha", "gamma", "beta"]
    assert not load_entry(alpha).verified, "without the organiser's key nothing is verified"


def test_tampered_results_are_not_verified(submissions, result):
    alpha = submissions[0]
    rows = _results(result, 8, 10)
    rows[9] = rows[9].model_copy(update={"code": ExitCode.TASK_SUCCESS.value, "success": True})
    write_shard(alpha / "results.parquet", rows, EpisodeResult)  # changed after the organiser signed
    entry = _entry(alpha)
    assert not entry.verified and not entry.ranked and entry.summary.overall.successes == 9
    assert "results.parquet differs from the signed one" in entry.labels[0]
    # a self-written verification.json naming the new results' sha256 proves nothing
    sha = hashlib.sha256((alpha / "results.parquet").read_bytes()).hexdigest()
    (alpha / "verification.json").write_text(json.dumps({"ok": True, "results_sha256": sha}))
    assert not _entry(alpha).verified
    # nor does a signature the submitter made with a key of their own
    sign_submission(alpha, Ed25519PrivateKey.generate(), kind="evaluated")
    assert not _entry(alpha).verified and "not signed by the configured organiser key" in _entry(alpha).labels[0]
    (alpha / "signature.json").write_text("{not json")
    assert not _entry(alpha).verified


def test_missing_or_malformed_files_name_the_file(submissions):
    alpha, beta, gamma = submissions
    (alpha / "metadata.json").unlink()
    with pytest.raises(InvalidInputError) as missing:
        load_entry(alpha)
    message = str(missing.value)
    assert "\n" not in message and message.startswith(str(alpha / "metadata.json")) and "missing" in message

    (beta / "results.parquet").write_bytes(b"not parquet at all")
    with pytest.raises(InvalidInputError, match=r"results\.parquet: not a readable Parquet file") as bad:
        load_entry(beta)
    assert "\n" not in str(bad.value)

    (gamma / "metadata.json").write_text('{"agent": "gamma"}')
    with pytest.raises(
        InvalidInputError, match=r"metadata\.json: not valid submission metadata \(track: Field required\)"
    ):
        load_entry(gamma)
    (gamma / "metadata.json").unlink()
    with pytest.raises(InvalidInputError, match=r"metadata\.json: missing"):
        load_entry(gamma)


def test_rows_that_are_not_episode_results_are_refused(tmp_path, result):
    folder = _submission(tmp_path / "odd", "odd", _results(result, 1, 2), verify=False)
    pq.write_table(pa.table({"scene_id": ["x"], "success": [True]}), folder / "results.parquet")
    with pytest.raises(
        InvalidInputError, match=r"results\.parquet: row 0 is not a valid EpisodeResult \(index: Field required\)"
    ):
        load_entry(folder)
    rows = [r.model_copy(update={"code": "exploded"}) for r in _results(result, 1, 2)]
    write_shard(folder / "results.parquet", rows, EpisodeResult)
    with pytest.raises(
        InvalidInputError, match=r"results\.parquet: episode '\w+': unknown exit code 'exploded'"
    ):
        load_entry(folder)


def test_leaderboard_renders_in_headless_chromium(submissions, tmp_path):
    page = render_leaderboard([_entry(s) for s in submissions], tmp_path / "site")
    assert page == tmp_path / "site" / "index.html"
    html = page.read_text(encoding="utf-8")
    assert not re.search(r"<(script|link|img)\b|\bsrc=|https?://", html)  # no external resources
    dom = _dump_dom(page, tmp_path)
    rows = re.findall(
        r'<tr class="entry" data-agent="([^"]+)" data-verified="(true|false)" data-ranked="(?:true|false)">(.*?)</tr>',
        dom, flags=re.S
    )
    assert [(agent, verified) for agent, verified, _ in rows] == [
        ("alpha", "true"),
        ("gamma", "true"),
        ("beta", "false"),
    ]
    cells = {
        agent: [
            re.sub(r"\s+", " ", re.sub(r"<[^>]+>", "", c)).strip()
            for c in re.findall(r"<td[^>]*>(.*?)</td>", body, flags=re.S)
        ]
        for agent, _, body in rows
    }
    assert [cells[a][0] for a in ("alpha", "gamma", "beta")] == ["1", "2", "–"]  # rank; beta is not ranked
    assert cells["alpha"][1:8] == [
        "alpha ✓ verified (signed by the organiser)",
        "1.0",
        "state",
        "alpha0123456",
        "10",
        "80.0",
        "49.0–94.3",
    ]
    assert cells["beta"][1].startswith("beta ✗ not verified not verified: no valid signature.json")
    assert cells["gamma"][1] == "gamma ✓ verified (signed by the organiser)"
    assert 'title="alpha0123456789abcdef"' in rows[0][2]  # the full commit on hover
    # per-family columns, in Table I order: alpha's episodes 0-7 succeed; family = index mod 3 → 3/4, 3/3, 2/3
    assert re.findall(r'<th class="family">([^<]+)</th>', dom) == list(FAMILIES)
    family = dict(re.findall(r'<td class="family" data-family="([^"]+)">([^<]+)</td>', rows[0][2]))
    assert family == {"measure_weight_single": "75.0", "stack": "100.0", "stack_order": "66.7"}
    # the failure breakdown: one column per outcome category
    shares = dict(re.findall(r'data-category="([^"]+)">([^<]+)</td>', rows[1][2]))
    assert list(shares) == list(CATEGORIES)
    assert (
        shares["Task success"] == "30.0"
        and shares["Loop detected"] == "70.0"
        and shares["Physics error"] == "0.0"
    )


def test_boards_are_split_by_dataset_split_kind_track_disturbance_and_profile(submissions, tmp_path):
    entries = [_entry(s) for s in submissions]

    def moved(entry, **fields):
        return entry.model_copy(update={"metadata": entry.metadata.model_copy(update=fields)})

    others = [moved(entries[2], dataset="YCB-VRB"), moved(entries[2], track="vision"), moved(entries[2], disturb=True),
              moved(entries[2], weight_profile="heavy"), moved(entries[2], split_kind="challenge")]
    html = render_leaderboard([entries[0], *others], tmp_path / "site").read_text(encoding="utf-8")
    titles = re.findall(r"<h2>([^<]+)</h2>", html)
    assert len(titles) == 6 and f"SHOP-VRB2 / test (reproducible) / state track / weights default / protocol {PROTOCOL_VERSION}" in titles
    assert {f"SHOP-VRB2 / test (challenge) / state track / weights default / protocol {PROTOCOL_VERSION}",
            f"SHOP-VRB2 / test (reproducible) / vision track / weights default / protocol {PROTOCOL_VERSION}",
            f"SHOP-VRB2 / test (reproducible) / state track / disturbed / weights default / protocol {PROTOCOL_VERSION}",
            f"SHOP-VRB2 / test (reproducible) / state track / weights heavy / protocol {PROTOCOL_VERSION}",
            f"YCB-VRB / test (reproducible) / state track / weights default / protocol {PROTOCOL_VERSION}"} < set(titles)
    assert re.findall(r'<td class="rank">(\d+)</td>', html) == ["1"] * 6


def test_grants_partial_and_off_protocol_runs_are_shown_but_never_ranked(tmp_path, result):
    rows = _results(result, 9, 10)
    shown = {}
    for name, fields in {"oracle": {"grants": ["program", "planner"]},
                         "subset": {"partial": True, "filters": {"families": "stack"}},
                         "budget": {"max_primitives": 80}, "seeded": {"seed": 3}}.items():
        folder = _submission(tmp_path / name, name, rows, verify=False)
        meta = submission_metadata(agent=name, episodes=len(rows), **fields)
        (folder / "metadata.json").write_text(meta.model_dump_json(indent=2))
        sign_submission(folder, ORGANISER, kind="evaluated")  # signed: verified, but still not rankable
        shown[name] = _entry(folder)
    fair = _entry(_submission(tmp_path / "fair", "fair", _results(result, 2, 10), verify=True))
    assert all(e.verified and not e.ranked for e in shown.values()) and fair.ranked
    assert "grants: program, planner" in shown["oracle"].labels
    assert "partial: families stack" in shown["subset"].labels
    assert "off protocol: max_primitives 80" in shown["budget"].labels
    assert "off protocol: seed 3" in shown["seeded"].labels
    html = render_leaderboard([fair, *shown.values()], tmp_path / "site").read_text(encoding="utf-8")
    assert re.findall(r'<td class="rank">([^<]+)</td>', html) == ["1", "–", "–", "–", "–"]
    assert "grants: program, planner" in html


def test_success_per_level_is_shown_next_to_the_iid_number(submissions, tmp_path, result):
    iid = _entry(submissions[0])  # alpha: 8/10 on test, signed
    level = _entry(_submission(tmp_path / "level" / "alpha", "alpha", _results(result, 4, 10), verify=True))
    level = level.model_copy(update={"metadata": level.metadata.model_copy(update={"split": "heldout_combinations"})})
    html = render_leaderboard([iid, level, _entry(submissions[2])], tmp_path / "site").read_text(encoding="utf-8")
    assert "<h2>Generalisation levels</h2>" in html
    rows = re.findall(r'<tr class="level-row" data-agent="(\w+)">(.*?)</tr>', html, re.S)
    assert [name for name, _ in rows] == ["alpha"], "gamma has no level run"
    cells = dict(re.findall(r'<td data-split="(\w+)">([^<]*)</td>', rows[0][1]))
    assert cells == {"test": "80.0 ✓", "heldout_combinations": "40.0 ✓"}
    plain = render_leaderboard([iid], tmp_path / "plain").read_text(encoding="utf-8")
    assert "Generalisation levels" not in plain
