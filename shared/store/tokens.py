"""API tokens: created once in plain text, kept as a SHA-256 digest, checked in constant time.

A token reads ``smr_<id>_<secret>``: the id finds the row, the secret's digest is compared
with :func:`hmac.compare_digest`, and an unknown id is compared against a dummy digest, so
that neither a wrong id nor a wrong secret answers faster.
"""

from __future__ import annotations

import hashlib
import hmac
import re
import secrets
import time

from sqlalchemy.orm import Session

from shared.errors import InvalidInput, Unauthorized
from shared.store.models import ApiTokenRow

TOKEN_PREFIX = "smr"
"""First part of every token, so that leaked ones are easy to recognise."""

_TOKEN_RE = re.compile(rf"^{TOKEN_PREFIX}_([0-9a-f]{{12}})_([A-Za-z0-9_\-]{{43}})$")
_ID_RE = re.compile(r"^[0-9a-f]{12}$")
_DUMMY_DIGEST = hashlib.sha256(b"no such token").hexdigest()


def _digest(secret: str) -> str:
    return hashlib.sha256(secret.encode()).hexdigest()


def create_token(session: Session, owner: str) -> str:
    """Add a token for ``owner``; the plain text is returned once and never stored."""
    token_id = secrets.token_hex(6)
    secret = secrets.token_urlsafe(32)
    session.add(
        ApiTokenRow(
            id=token_id,
            owner=owner,
            digest=_digest(secret),
            created_at=time.time(),
            revoked=False,
        )
    )
    session.flush()
    return f"{TOKEN_PREFIX}_{token_id}_{secret}"


def verify_token(session: Session, token: str) -> str:
    """The owner of ``token``; Unauthorized for a malformed, unknown or revoked one."""
    match = _TOKEN_RE.match(token or "")
    if match is None:
        raise Unauthorized("malformed API token")
    token_id, secret = match.groups()
    row = session.get(ApiTokenRow, token_id)
    expected = row.digest if row is not None and not row.revoked else _DUMMY_DIGEST
    if not hmac.compare_digest(_digest(secret), expected) or row is None or row.revoked:
        raise Unauthorized("unknown or revoked API token")
    return row.owner


def token_id(text: str) -> str:
    """The id of a token given whole or as its id alone; InvalidInput for anything else."""
    match = _TOKEN_RE.match(text)
    if match is not None:
        return match.group(1)
    if _ID_RE.match(text):
        return text
    raise InvalidInput("not an API token or token id (smr_<12 hex>_<secret>, or the 12 hex)")


def revoke_token(session: Session, token_id: str) -> bool:
    """Revoke a token by id; False if there is none."""
    row = session.get(ApiTokenRow, token_id)
    if row is None:
        return False
    row.revoked = True
    return True
