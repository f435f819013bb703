"""The API router: one router per resource under /api, all behind `authorize` but sign-in."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from app.api.errors import errors
from app.api.routes import (
    camera,
    datasets,
    experiments,
    live,
    models,
    policies,
    rig,
    rigs,
    runs,
    session,
    vision,
)
from app.api.security import authorize

# Any /api request: a foreign Host (400), a foreign Origin (403), a body over the limit (413),
# invalid parameters (422).
api_router = APIRouter(prefix="/api", responses=errors(400, 403, 413, 422))
api_router.include_router(session.sign_in_router)

guarded = APIRouter(dependencies=[Depends(authorize)], responses=errors(401, 403))
for module in (
    session,
    rig,
    rigs,
    runs,
    models,
    policies,
    experiments,
    datasets,
    camera,
    vision,
    live,
):
    guarded.include_router(module.router)
api_router.include_router(guarded)
