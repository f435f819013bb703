"""The live fan-out: every client gets every message in order, and the event loop is never held
for all clients at once."""

from __future__ import annotations

import asyncio
import json
import random

from app.service.broadcast import Broadcaster
from tests.apart import run_apart


def _texts(queue: asyncio.Queue[str | None]) -> list[str | None]:
    found = []
    while not queue.empty():
        found.append(queue.get_nowait())
    return found


async def _settled() -> None:
    """Until the fan-out has handed out everything (it yields a turn per client)."""
    for _ in range(10_000):
        await asyncio.sleep(0)


def test_clients_that_come_and_go_get_every_message_from_their_start_in_order() -> None:
    async def scenario() -> None:
        broadcaster = Broadcaster(asyncio.get_running_loop(), queue_size=10_000)
        rng = random.Random(0)
        clients: dict[asyncio.Queue, int] = {}  # queue → the first message it must get
        left: dict[asyncio.Queue, int] = {}  # queue → messages published before it left
        for number in range(300):
            if rng.random() < 0.1 or not clients:
                clients[broadcaster.subscribe()] = number
            if rng.random() < 0.05 and len(clients) > 1:
                queue = rng.choice(list(clients))
                broadcaster.unsubscribe(queue)
                left[queue] = number
            broadcaster.publish({"n": number})
            await asyncio.sleep(0)  # its fan-out starts: later subscribers do not get it
            for _ in range(rng.randrange(3)):  # the hand-out sometimes behind, sometimes not
                await asyncio.sleep(0)
        await _settled()
        for queue, first in clients.items():
            got = [json.loads(text)["n"] for text in _texts(queue)]
            if queue in left:  # what it got before it left, in order, nothing skipped
                assert got == list(range(first, first + len(got)))
                assert first + len(got) <= left[queue]
            else:
                assert got == list(range(first, 300))

    run_apart(scenario())


def test_a_callback_scheduled_behind_a_message_runs_before_the_last_client_has_it() -> None:
    """A request arriving while a message goes out to a hundred viewers waits for a few of them,
    not for all: the fan-out gives the event loop a turn between clients."""

    async def scenario() -> list[int]:
        broadcaster = Broadcaster(asyncio.get_running_loop())
        queues = [broadcaster.subscribe() for _ in range(100)]
        handed: list[int] = []
        loop = asyncio.get_running_loop()
        broadcaster.publish({"type": "frame"})
        await asyncio.sleep(0)  # the fan-out's first turn
        loop.call_soon(lambda: handed.append(sum(not q.empty() for q in queues)))
        await _settled()
        assert all(q.qsize() == 1 for q in queues)
        return handed

    (handed_when_it_ran,) = run_apart(scenario())
    assert handed_when_it_ran <= 3


def test_a_full_queue_loses_its_oldest_and_close_ends_every_stream() -> None:
    async def scenario() -> None:
        broadcaster = Broadcaster(asyncio.get_running_loop(), queue_size=3)
        slow, other = broadcaster.subscribe(), broadcaster.subscribe()
        for number in range(5):
            broadcaster.publish({"n": number})
        await _settled()
        assert [json.loads(t)["n"] for t in _texts(slow)] == [2, 3, 4]
        assert broadcaster.dropped == 4  # two for each client
        broadcaster.close()
        assert _texts(other)[-1] is None and _texts(slow) == [None]
        broadcaster.publish({"n": 5})  # after the close: nothing
        await _settled()
        assert _texts(other) == []

    run_apart(scenario())
