"""The rig: status, e-stop, reset, and stopping the current run."""

from __future__ import annotations

import anyio
from fastapi import APIRouter

from app.api.deps import RigDep
from app.api.errors import errors
from app.api.schemas import RigOut
from app.api.security import VIEWER_MAY_CALL

router = APIRouter(prefix="/rig", tags=["rig"])
ESTOP_THREADS = anyio.CapacityLimiter(4)  # e-stops at once; each takes a moment


@router.get("")
async def read_rig(rig: RigDep) -> RigOut:
    """On the event loop: the status reads the loop without its lock, and a hop to a worker
    thread and back cost more than the status itself (polled at 20 Hz by each viewer)."""
    return RigOut.of(rig.status())


@router.post("/estop", openapi_extra=VIEWER_MAY_CALL)
async def estop(rig: RigDep) -> RigOut:
    """Hold the arm where it is; a viewer may press it too: a stop is always safe."""
    # On worker threads of its own: requests that keep the shared ones busy (a viewer's
    # downloads, say) never hold an e-stop up, and the servo write it may wait out never holds
    # up the event loop.
    await anyio.to_thread.run_sync(rig.estop, limiter=ESTOP_THREADS)
    return RigOut.of(rig.status())


@router.post("/reset", responses=errors(409))
def reset(rig: RigDep) -> RigOut:
    """Leave e-stop once the drivers answer and the recorder writes again; outside e-stop nothing
    is touched; 409 naming the fault while the drivers or the recorder are lost."""
    rig.reset()
    return RigOut.of(rig.status())


@router.post("/stop")
def stop(rig: RigDep) -> RigOut:
    rig.stop()
    return RigOut.of(rig.status())
