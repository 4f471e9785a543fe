"""Shared request dependencies, written once: the database session and the admin check."""

from __future__ import annotations

import secrets
from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Header, HTTPException, Request
from sqlalchemy.orm import Session, sessionmaker

from server.config import Settings


def db_session(request: Request) -> Iterator[Session]:
    factory: sessionmaker[Session] = request.app.state.sessions
    with factory() as db:
        yield db


def require_admin(request: Request, authorization: Annotated[str | None, Header()] = None) -> None:
    """The admin secret as `Authorization: Bearer <secret>`; the admin API is off without a configured secret."""
    settings: Settings = request.app.state.settings
    if settings.admin_secret is None:
        raise HTTPException(503, "the admin API is disabled: set IBTS_ADMIN_SECRET")
    expected = f"Bearer {settings.admin_secret}"
    if authorization is None or not secrets.compare_digest(authorization.encode(), expected.encode()):
        raise HTTPException(401, "missing or wrong admin secret (Authorization: Bearer <secret>)")


DbSession = Annotated[Session, Depends(db_session)]
Admin = Depends(require_admin)
