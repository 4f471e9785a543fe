"""Shared request dependencies, written once: the database session and the admin check."""

from __future__ import annotations

import hashlib
import hmac
import secrets
import time
from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Header, HTTPException, Request
from sqlalchemy.orm import Session, sessionmaker

from server.config import Settings
from server.study_flow import StudyFlow


def db_session(request: Request) -> Iterator[Session]:
    factory: sessionmaker[Session] = request.app.state.sessions
    with factory() as db:
        yield db


ADMIN_COOKIE = "ibts_admin"


def admin_cookie(secret: str, expires: int) -> str:
    """A session cookie value `<expiry>.<HMAC>`, signed with a key derived from the admin secret."""
    key = hashlib.sha256(b"ibts-admin-session:" + secret.encode()).digest()
    return f"{expires}.{hmac.new(key, str(expires).encode(), hashlib.sha256).hexdigest()}"


def is_admin_cookie(secret: str, value: str | None) -> bool:
    if not value or "." not in value:
        return False
    expires = value.split(".", 1)[0]
    if not expires.isdigit() or int(expires) < time.time():
        return False
    return secrets.compare_digest(value.encode(), admin_cookie(secret, int(expires)).encode())


def require_admin(request: Request, authorization: Annotated[str | None, Header()] = None) -> None:
    """The admin secret as `Authorization: Bearer <secret>`, or the session cookie set by the login form.

    The admin API is off without a configured secret.
    """
    settings: Settings = request.app.state.settings
    if settings.admin_secret is None:
        raise HTTPException(503, "the admin API is disabled: set IBTS_ADMIN_SECRET")
    if is_admin_cookie(settings.admin_secret, request.cookies.get(ADMIN_COOKIE)):
        return
    expected = f"Bearer {settings.admin_secret}"
    if authorization is None or not secrets.compare_digest(authorization.encode(), expected.encode()):
        raise HTTPException(401, "missing or wrong admin secret (log in, or Authorization: Bearer <secret>)")


def study_flow(request: Request) -> StudyFlow:
    flow: StudyFlow = request.app.state.study
    return flow


DbSession = Annotated[Session, Depends(db_session)]
Admin = Depends(require_admin)
Flow = Annotated[StudyFlow, Depends(study_flow)]
