"""The API router: includes one router per resource under /api."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.routes import camera, live, models, policies, rig, runs, vision

api_router = APIRouter(prefix="/api")
for module in (rig, runs, models, policies, camera, vision, live):
    api_router.include_router(module.router)
