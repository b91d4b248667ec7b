"""Organiser-hosted challenge evaluation end to end, as two real processes: the participant serves an agent
(``shopvrb2 serve``), the organiser evaluates it on the challenge split over TCP with the signing key, and
``verify`` and ``leaderboard`` accept the signed result; one flipped byte anywhere is rejected."""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import sys
import time

import pytest

from shopvrb2.evaluator.remote import RemoteAgent
from shopvrb2.evaluator.runner import AgentFailure
from shopvrb2.evaluator.signing import keygen
from shopvrb2.io.shards import sha256_file

CLI = [sys.executable, "-m", "shopvrb2.cli"]


def _cli(*args):
    return subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True, timeout=600)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def hosted(challenge_dataset, tmp_path_factory):
    """A participant's served agent evaluated by the organiser: (results folder, scores file, keys)."""
    root = tmp_path_factory.mktemp("hosted")
    private, public = keygen(root / "organiser")
    port = _free_port()
    scores = root / "participant" / "scores.json"
    server = subprocess.Popen([*CLI, "serve", "random", "--port", str(port), "--host", "127.0.0.1", "--scores",
                               str(scores)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out = root / "organiser-results"
        run = _cli("evaluate", f"tcp://127.0.0.1:{port}", "--data", challenge_dataset, "--split", "test",
                   "--sign-key", private, "--out", out, "-w", "0", "--name", "team-random")
        assert run.returncode == 0, run.stderr
        for _ in range(100):  # the scores message is handled right after the run
            if scores.exists():
                break
            time.sleep(0.1)
    finally:
        link = RemoteAgent(f"tcp://127.0.0.1:{port}", 5.0)
        try:
            link.stop()
        except AgentFailure:
            pass
        link.close()
        server.wait(timeout=30)
    return out, scores, public


def test_the_participant_gets_aggregate_scores_per_family_only(hosted):
    out, scores, _ = hosted
    payload = json.loads(scores.read_text())
    assert set(payload) == {"overall", "families"} and payload["overall"]["n"] == 1
    assert all(set(v) == {"n", "successes"} for v in payload["families"].values())
    assert "SHOP_VRB2" not in scores.read_text(), "no scene ids, outcomes or truth per episode"


def test_signed_hosted_results_verify_and_rank(hosted, challenge_dataset, tmp_path):
    out, _, public = hosted
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["sandbox"] == "hosted" and meta["split_kind"] == "challenge" and meta["grants"] == []
    assert _cli("verify", out, "--data", challenge_dataset, "-w", "0").returncode == 0
    board = _cli("leaderboard", out, "--public-key", public, "--fingerprint",
                 sha256_file(challenge_dataset / "manifest.json"), "--out", tmp_path / "site")
    assert board.returncode == 0 and "1 verified, 1 ranked" in board.stdout, board.stdout + board.stderr
    assert "team-random" in (tmp_path / "site" / "index.html").read_text()


@pytest.mark.parametrize("name", ["metadata.json", "results.parquet", "actions.parquet", "signature.json"])
def test_one_flipped_byte_anywhere_is_rejected(hosted, challenge_dataset, tmp_path, name):
    out, _, public = hosted
    copy = tmp_path / "copy"
    shutil.copytree(out, copy, ignore=shutil.ignore_patterns("parts"))
    data = bytearray((copy / name).read_bytes())
    at = data.find(b'"successes"') if name == "metadata.json" else len(data) // 2
    at = at if at > 0 else len(data) // 2
    data[at] ^= 0x01
    (copy / name).write_bytes(bytes(data))
    board = _cli("leaderboard", copy, "--public-key", public, "--out", tmp_path / "site")
    if board.returncode == 0:
        assert "0 verified, 0 ranked" in board.stdout, board.stdout
    else:  # a file that no longer parses is refused outright, naming it
        assert board.returncode == 2 and name in board.stderr
