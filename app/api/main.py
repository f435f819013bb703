"""The API router: one router per resource under /api, all behind `authorize` but sign-in."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from app.api.routes import camera, datasets, live, models, policies, rig, runs, session, vision
from app.api.security import authorize

api_router = APIRouter(prefix="/api")
api_router.include_router(session.sign_in_router)

guarded = APIRouter(
    dependencies=[Depends(authorize)],
    responses={
        401: {"description": "no valid credentials"},
        403: {"description": "a viewer's or a cross-site request, or no CSRF token"},
    },
)
for module in (session, rig, runs, models, policies, datasets, camera, vision, live):
    guarded.include_router(module.router)
api_router.include_router(guarded)
