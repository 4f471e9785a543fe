"""Shared request dependencies, written once: the settings, database session, study flow, live rooms, admin check."""

from __future__ import annotations

import hashlib
import hmac
import math
import secrets
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from typing import Annotated
from urllib.parse import urlsplit

from fastapi import Depends, Header, HTTPException, Request
from fastapi.requests import HTTPConnection
from sqlalchemy.orm import Session, sessionmaker

from server.config import Settings
from server.rooms import RoomRegistry
from server.study_flow import StudyFlow


def db_session(request: Request) -> Iterator[Session]:
    factory: sessionmaker[Session] = request.app.state.sessions
    with factory() as db:
        yield db


ADMIN_COOKIE = "ibts_admin"


class AdminSessions:
    """The admin sessions this process handed out: a login adds one, a logout deletes it (thread-safe).

    The cookie names its session, so a copy of it stops working at logout; a restarted server knows none,
    and every experimenter logs in again.
    """

    def __init__(self) -> None:
        self._live: dict[str, int] = {}
        self._lock = threading.Lock()

    def open(self, expires: int) -> str:
        session = secrets.token_urlsafe(18)
        with self._lock:
            now = time.time()
            self._live = {s: e for s, e in self._live.items() if e >= now}  # forget the expired ones
            self._live[session] = expires
        return session

    def is_live(self, session: str) -> bool:
        with self._lock:
            return self._live.get(session, 0) >= time.time()

    def close(self, session: str) -> None:
        with self._lock:
            self._live.pop(session, None)


def admin_cookie(secret: str, expires: int, session: str) -> str:
    """A session cookie value `<expiry>.<session>.<HMAC>`, signed with a key derived from the admin secret."""
    key = hashlib.sha256(b"ibts-admin-session:" + secret.encode()).digest()
    signed = f"{expires}.{session}"
    return f"{signed}.{hmac.new(key, signed.encode(), hashlib.sha256).hexdigest()}"


def cookie_session(secret: str, value: str | None) -> str | None:
    """The session a well-signed, unexpired cookie names (None for anything else: no session, and no error)."""
    parts = (value or "").split(".")
    if len(parts) != 3:
        return None
    expires, session, _ = parts
    if not (expires.isascii() and expires.isdigit() and len(expires) <= 12) or int(expires) < time.time():
        return None  # a malformed or forged expiry
    expected = admin_cookie(secret, int(expires), session)
    return session if secrets.compare_digest(str(value).encode(), expected.encode()) else None


def is_admin_cookie(secret: str, value: str | None, sessions: AdminSessions) -> bool:
    session = cookie_session(secret, value)
    return session is not None and sessions.is_live(session)


def admin_sessions(request: HTTPConnection) -> AdminSessions:
    """The app's admin sessions (made on first use when `create_app` did not make them)."""
    sessions = getattr(request.app.state, "admin_sessions", None)
    if not isinstance(sessions, AdminSessions):
        sessions = request.app.state.admin_sessions = AdminSessions()
    return sessions


class LoginLimiter:
    """Count wrong admin secrets per client address; refuse an address that gave too many lately.

    After `tries` wrong secrets within `window_s`, every try from that address is refused (429) until the oldest
    counted one is `window_s` old. While an address is refused, a correct secret from it is refused too, so the
    answer tells a guesser nothing; other addresses, and sessions already logged in, are not affected.
    Thread-safe (sync dependencies run in a worker thread).

    Examples:
        >>> limiter = LoginLimiter(tries=2, window_s=60, clock=lambda: 0.0)
        >>> limiter.refuse("10.0.0.1"); limiter.refuse("10.0.0.1")
        >>> limiter.retry_after("10.0.0.1"), limiter.retry_after("10.0.0.2")
        (60.0, 0.0)
    """

    MAX_ADDRESSES = 10_000
    """Past this many addresses, those with no wrong try in the window are forgotten."""

    def __init__(self, *, tries: int = 5, window_s: float = 60.0, clock: Callable[[], float] = time.monotonic) -> None:
        self.tries, self.window_s, self.clock = tries, window_s, clock
        self._wrong: dict[str, deque[float]] = {}
        self._lock = threading.Lock()

    def retry_after(self, address: str) -> float:
        """Seconds until `address` may try a secret again (0.0: now)."""
        with self._lock:
            times = self._recent(address)
            return max(0.0, times[0] + self.window_s - self.clock()) if len(times) >= self.tries else 0.0

    def refuse(self, address: str) -> None:
        """Count one wrong secret from `address`."""
        with self._lock:
            if address not in self._wrong and len(self._wrong) >= self.MAX_ADDRESSES:
                for known in list(self._wrong):
                    self._recent(known)
            self._wrong.setdefault(address, deque()).append(self.clock())

    def _recent(self, address: str) -> deque[float]:
        """The address's wrong tries within the window (older ones dropped; the lock held)."""
        times = self._wrong.get(address, deque())
        while times and times[0] <= self.clock() - self.window_s:
            times.popleft()
        if not times:
            self._wrong.pop(address, None)
        return times


def login_limiter(request: Request) -> LoginLimiter:
    """The app's limiter of wrong admin secrets (made on first use when `create_app` did not make one)."""
    state = request.app.state
    limiter: LoginLimiter | None = getattr(state, "login_limiter", None)
    if limiter is None:
        limiter = state.login_limiter = LoginLimiter()
    return limiter


def client_address(request: Request) -> str:
    """The client's address (behind a proxy on 127.0.0.1, uvicorn takes it from X-Forwarded-For)."""
    return request.client.host if request.client else ""


def check_login_rate(request: Request) -> None:
    """Refuse with 429 and `Retry-After` a client that gave too many wrong admin secrets lately."""
    wait = login_limiter(request).retry_after(client_address(request))
    if wait > 0:
        seconds = math.ceil(wait)
        raise HTTPException(429, f"too many wrong admin secrets from this address: try again in {seconds} s",
                            headers={"Retry-After": str(seconds)})


TOTAL = "*"
"""The key under which `throttle` counts every address together."""


def throttle(request: Request, name: str, per_min: int, what: str, total_per_min: int | None = None) -> None:
    """Count one `what` from the client's address; past `per_min` in a minute, refuse with 429 and `Retry-After`.

    Past `total_per_min` in a minute from all addresses together (many addresses, a botnet), refuse everyone
    alike. Each `name` has its own sliding windows (a `LoginLimiter` counting every request, not wrong ones).
    """
    state = request.app.state
    limiters: dict[str, LoginLimiter] | None = getattr(state, "throttles", None)
    if limiters is None:  # made on first use, as the login limiter is
        limiters = state.throttles = {}
    limiter = limiters.setdefault(name, LoginLimiter(tries=per_min, window_s=60.0))
    address = client_address(request)
    counted = [(limiter, address, f"too many {what} from this address")]
    if total_per_min is not None:
        total = limiters.setdefault(f"{name}{TOTAL}", LoginLimiter(tries=total_per_min, window_s=60.0))
        counted.append((total, TOTAL, f"the server is taking too many {what} right now"))
    for window, key, why in counted:
        if (wait := window.retry_after(key)) > 0:
            seconds = math.ceil(wait)
            raise HTTPException(429, f"{why}: try again in {seconds} s", headers={"Retry-After": str(seconds)})
    for window, key, _ in counted:
        window.refuse(key)


SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})


def same_origin(request: Request) -> bool:
    """Whether a request's `Origin` (or, without one, its `Referer`) names this server's host; none at all passes.

    Browsers send `Origin` with every POST, so a page of another site that makes an experimenter's browser post
    with its admin cookie is caught here; clients that send neither (scripts, curl) are not browsers riding a
    cookie. The host is compared, not the scheme, so a TLS proxy in front changes nothing.
    """
    claimed = request.headers.get("origin") or request.headers.get("referer")
    if not claimed:
        return True
    return urlsplit(claimed).netloc == request.headers.get("host", "")


def require_admin(request: Request, authorization: Annotated[str | None, Header()] = None) -> None:
    """The admin secret as `Authorization: Bearer <secret>`, or the session cookie set by the login form.

    A request with the cookie that changes something must come from this server's pages (`same_origin`). The
    admin API is off without a configured secret. A wrong bearer secret counts towards the login rate limit
    like a wrong login; no credentials at all is a plain 401.
    """
    settings: Settings = request.app.state.settings
    if settings.admin_secret is None:
        raise HTTPException(503, "the admin API is disabled: set IBTS_ADMIN_SECRET")
    if is_admin_cookie(settings.admin_secret, request.cookies.get(ADMIN_COOKIE), admin_sessions(request)):
        if request.method not in SAFE_METHODS and not same_origin(request):
            raise HTTPException(403, "a cross-site request to change something is refused (its Origin is not "
                                     "this server's)")
        return
    if authorization is None:
        raise HTTPException(401, "missing or wrong admin secret (log in, or Authorization: Bearer <secret>)")
    check_login_rate(request)
    expected = f"Bearer {settings.admin_secret}"
    if not secrets.compare_digest(authorization.encode(), expected.encode()):
        login_limiter(request).refuse(client_address(request))
        raise HTTPException(401, "missing or wrong admin secret (log in, or Authorization: Bearer <secret>)")


def study_flow(request: Request) -> StudyFlow:
    flow: StudyFlow = request.app.state.study
    return flow


def room_registry(connection: HTTPConnection) -> RoomRegistry:
    """The process's live games, made in `create_app` (for requests and websockets alike)."""
    rooms: RoomRegistry = connection.app.state.rooms
    return rooms


def app_settings(connection: HTTPConnection) -> Settings:
    settings: Settings = connection.app.state.settings
    return settings


DbSession = Annotated[Session, Depends(db_session)]
Admin = Depends(require_admin)
Flow = Annotated[StudyFlow, Depends(study_flow)]
Rooms = Annotated[RoomRegistry, Depends(room_registry)]
AppSettings = Annotated[Settings, Depends(app_settings)]
