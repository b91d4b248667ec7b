"""The organiser's secret: what a challenge split is drawn from instead of the public dataset seed.

``shopvrb2 generate --secret FILE`` draws every private split (object sets, placements, hidden properties,
instructions, demonstration and evaluation sensor noise) from seeds derived from the secret with HMAC-SHA256,
so the public seed alone never reproduces it. The secret is never written anywhere; the job file records
only :func:`secret_id` (a keyed hash), so a resume with another secret is refused.
"""

from __future__ import annotations

import hashlib
import hmac
from pathlib import Path

from shopvrb2.errors import InvalidInputError

MIN_SECRET_BYTES = 16


def read_secret(path: Path | str) -> bytes:
    """The secret bytes of ``path`` (at least 16 bytes; e.g. ``head -c 32 /dev/urandom > secret.key``)."""
    path = Path(path)
    try:
        secret = path.read_bytes().strip()
    except OSError as exc:
        raise InvalidInputError(f"--secret {path}: cannot be read ({exc.strerror}); make one with "
                                "'head -c 32 /dev/urandom > secret.key'") from None
    if len(secret) < MIN_SECRET_BYTES:
        raise InvalidInputError(f"--secret {path}: {len(secret)} bytes is too short to keep a split private; use at "
                                f"least {MIN_SECRET_BYTES} random bytes ('head -c 32 /dev/urandom > {path}')")
    return secret


def derive_seed(secret: bytes, *labels: str) -> int:
    """A 63-bit seed from the secret and ``labels`` (dataset, split, purpose): unpredictable without the secret."""
    digest = hmac.new(secret, "\x1f".join(labels).encode(), hashlib.sha256).digest()
    return int.from_bytes(digest[:8], "big") >> 1


def derive_key(secret: bytes, *labels: str) -> str:
    """A 256-bit key (hex) from the secret and ``labels``, e.g. the evaluation noise key of a split."""
    return hmac.new(secret, "\x1f".join(("key", *labels)).encode(), hashlib.sha256).hexdigest()


def secret_id(secret: bytes) -> str:
    """A public name of the secret (a keyed hash; it does not reveal the secret)."""
    return hmac.new(secret, b"shopvrb2 secret id", hashlib.sha256).hexdigest()[:16]
