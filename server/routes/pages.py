"""The HTML pages (the static files they load are mounted at `/static` by `create_app`)."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import FileResponse

WEB = Path(__file__).parents[2] / "web"
router = APIRouter(include_in_schema=False)


@router.get("/")
def landing() -> FileResponse:
    return FileResponse(WEB / "index.html")


@router.get("/play")
def play_page() -> FileResponse:
    return FileResponse(WEB / "play.html")


@router.get("/study")
def study_page() -> FileResponse:
    return FileResponse(WEB / "study.html")


@router.get("/admin")
def admin_page() -> FileResponse:
    return FileResponse(WEB / "admin.html")


@router.get("/favicon.ico")
def favicon() -> FileResponse:
    """The icon the pages link (`/static/favicon.svg`), for clients that ask the root for one anyway."""
    return FileResponse(WEB / "favicon.svg", media_type="image/svg+xml")
