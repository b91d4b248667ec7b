"""Results that cannot be forged: the organiser's evaluator signs what it ran, with Ed25519.

``shopvrb2 keygen`` makes the organiser's key pair. ``shopvrb2 evaluate --sign-key KEY`` (a hosted or
organiser-run evaluation) and ``shopvrb2 verify --sign-key KEY`` (a replayed submission) write
``signature.json``: a statement of what was run (the metadata with its dataset fingerprint, protocol, grants,
weight profile, shopvrb2 and MuJoCo versions; the sha256 of ``metadata.json``, ``results.parquet`` and
``actions.parquet``; how it was established) and its Ed25519 signature. The leaderboard is configured with
the organiser's public key and the official dataset fingerprint; an entry is verified only when that key
signed exactly the files it scores. A ``verification.json`` anyone can write counts for nothing.
"""

from __future__ import annotations

import base64
import json
import os
from dataclasses import dataclass
from pathlib import Path

from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey, Ed25519PublicKey

from shopvrb2.errors import InvalidInputError
from shopvrb2.io.layout import atomic_write_bytes, atomic_write_text
from shopvrb2.io.shards import sha256_file

PROTOCOL_VERSION = "11"  # benchmark protocol: fixed seed and budgets below, no truth in results, grants
# 3: the finger pads resist rolling (every grasp changed, so a run under 2 neither replays nor ranks beside one)
# 4: the squeeze reads only once both pads touch (a squeeze's trajectory changed)
# 5: the pads are crowned across too; the narrow glass is held at 15 N, preferably across segment middles
# 6: lower stops a finger above the rim it is over; move turns the hand clear of tall neighbours and rises
#    inwards from far out; the free spot measures round neighbours by their circles and a flat support by
#    what stands on it
# 7: the free spot keeps the forearm clear of the objects taller than it reaches down
# 8: a rising hand keeps inside the reach the arm holds at each height; the integral term's shift of the
#    set-point is bounded in length within the zone it works in
# 9: the free spot keeps each finger 2 cm outside the rim of a round neighbour taller than the fingers' bottom
# 10: a close that touches with one pad pushes on under force control (a grasp planned off the wall's centre)
# 11: weight answers allow the scale's measured 0.8 g simulated bias (was 0.5 g; still 3 σ); the generator
#     poses a move to a table part only where that half has room
PROTOCOL = {"seed": 0, "max_primitives": 60}  # what a ranked run must use
SIGNATURE = "signature.json"
SIGNED_FILES = ("metadata.json", "results.parquet", "actions.parquet")
KINDS = ("evaluated", "replayed")


def keygen(prefix: Path) -> tuple[Path, Path]:
    """Write a new key pair: ``PREFIX.key`` (private, mode 0600) and ``PREFIX.pub``; returns both paths."""
    prefix = Path(prefix)
    private, public = prefix.with_name(prefix.name + ".key"), prefix.with_name(prefix.name + ".pub")
    if private.exists():
        raise InvalidInputError(f"{private} exists; keep it (it signs the leaderboard's results) or choose another --out")
    key = Ed25519PrivateKey.generate()
    pem = key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption())
    atomic_write_bytes(private, pem)
    os.chmod(private, 0o600)
    atomic_write_bytes(public, key.public_key().public_bytes(serialization.Encoding.PEM,
                                                             serialization.PublicFormat.SubjectPublicKeyInfo))
    return private, public


def load_private_key(path: Path) -> Ed25519PrivateKey:
    try:
        key = serialization.load_pem_private_key(Path(path).read_bytes(), password=None)
    except (OSError, ValueError, TypeError) as exc:
        raise InvalidInputError(f"--sign-key {path}: not an Ed25519 private key ({exc}); make one with 'shopvrb2 keygen'") from None
    if not isinstance(key, Ed25519PrivateKey):
        raise InvalidInputError(f"--sign-key {path}: not an Ed25519 key; make one with 'shopvrb2 keygen'")
    return key


def load_public_key(path: Path) -> Ed25519PublicKey:
    try:
        key = serialization.load_pem_public_key(Path(path).read_bytes())
    except (OSError, ValueError) as exc:
        raise InvalidInputError(f"--public-key {path}: not a public key ({exc}); use the organiser's .pub file") from None
    if not isinstance(key, Ed25519PublicKey):
        raise InvalidInputError(f"--public-key {path}: not an Ed25519 public key; use the organiser's .pub file")
    return key


def _canonical(statement: dict) -> bytes:
    return json.dumps(statement, sort_keys=True, separators=(",", ":")).encode()


def statement_of(folder: Path, kind: str, extra: dict | None = None) -> dict:
    """What a signature covers: the metadata, the hashes of the signed files, and ``kind`` of evidence."""
    import mujoco

    from shopvrb2.evaluator.submission import load_metadata

    metadata = load_metadata(Path(folder) / "metadata.json")
    hashes = {}
    for name in SIGNED_FILES:
        path = Path(folder) / name
        if not path.exists():
            raise InvalidInputError(f"{path}: missing; a signed submission needs {', '.join(SIGNED_FILES)}")
        hashes[name] = sha256_file(path)
    return {"kind": kind, "metadata": metadata.model_dump(mode="json"), "sha256": hashes,
            "signer": {"mujoco_version": mujoco.__version__}, **(extra or {})}


def sign_submission(folder: Path, key: Ed25519PrivateKey, *, kind: str, extra: dict | None = None) -> dict:
    """Sign the submission in ``folder`` (write ``signature.json``); returns the statement."""
    statement = statement_of(folder, kind, extra)
    signature = key.sign(_canonical(statement))
    payload = {"statement": statement, "signature": base64.b64encode(signature).decode()}
    atomic_write_text(Path(folder) / SIGNATURE, json.dumps(payload, indent=2, sort_keys=True) + "\n")
    return statement


@dataclass(frozen=True)
class SignatureCheck:
    """The outcome of checking ``signature.json`` against a public key: ``ok`` or the reason why not."""

    ok: bool
    reason: str
    statement: dict | None = None


def check_signature(folder: Path, public_key: Ed25519PublicKey) -> SignatureCheck:
    """Whether ``public_key`` signed exactly the files now in ``folder``."""
    path = Path(folder) / SIGNATURE
    try:
        payload = json.loads(path.read_text(encoding="utf-8"))
        statement, signature = payload["statement"], base64.b64decode(payload["signature"], validate=True)
    except (OSError, ValueError, KeyError, TypeError):
        return SignatureCheck(False, "no valid signature.json (not signed by the organiser)")
    try:
        public_key.verify(signature, _canonical(statement))
    except InvalidSignature:
        return SignatureCheck(False, "signature.json is not signed by the configured organiser key")
    if statement.get("kind") not in KINDS:
        return SignatureCheck(False, "signature.json signs an unknown kind of evidence")
    for name in SIGNED_FILES:
        file = Path(folder) / name
        if not file.exists() or sha256_file(file) != statement.get("sha256", {}).get(name):
            return SignatureCheck(False, f"{name} differs from the signed one")
    return SignatureCheck(True, statement["kind"], statement)
