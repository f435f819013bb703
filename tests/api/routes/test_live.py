"""The live WebSocket: frame, revolution and run messages."""

from __future__ import annotations

from fastapi.testclient import TestClient

FRAME_KEYS = {"type", "t", "index", "h", "ok", "action", "targets", "mode", "run_id"}
REVOLUTION_KEYS = {"type", "run_id", "index", "h_bar", "action", "state", "valid", "settling"}


def test_live_streams_frames_revolutions_and_runs(client: TestClient) -> None:
    with client.websocket_connect("/api/live") as websocket:
        run = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": "a1*3"})
        run_id = run.json()["id"]
        messages: list[dict] = []
        while not any(m["type"] == "run" and m["run"]["status"] == "completed" for m in messages):
            messages.append(websocket.receive_json())
    frames = [m for m in messages if m["type"] == "frame"]
    assert frames and set(frames[-1]) == FRAME_KEYS
    indices = [m["index"] for m in frames]
    assert indices == sorted(indices)
    mine = [m for m in messages if m["type"] == "revolution" and m["run_id"] == run_id]
    assert [m["index"] for m in mine] == [0, 1, 2] and set(mine[0]) == REVOLUTION_KEYS
    runs = [m["run"] for m in messages if m["type"] == "run"]
    assert runs[0]["status"] == "running" and runs[0]["id"] == run_id
    held = [r for r in runs[1:] if r["settling"]]  # first it holds until the ball is at rest
    assert len(held) >= 2 and [len(r["settle_h_bars"]) for r in held] == list(
        range(1, len(held) + 1)
    )
    assert [r["revolutions_done"] for r in runs[1:] if not r["settling"]] == [1, 2, 3, 3]
