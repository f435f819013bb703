"""One active policy per rig: marking one clears the rig's others and no other rig's."""

from __future__ import annotations

from pathlib import Path

from sqlalchemy.orm import Session

from app.storage.db import make_engine
from app.storage.migrate import upgrade
from app.storage.models import PolicyRow
from app.storage.policies import active_policy_id, mark_active


def constant(rig: str, active: bool = False) -> PolicyRow:
    return PolicyRow(rig=rig, kind="constant", params={"action": "a0"}, label="a0", active=active)


def test_marking_a_policy_active_clears_its_rigs_others_only(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'gyre.db'}"
    upgrade(url)
    engine = make_engine(url)
    with Session(engine) as session:
        first, second, elsewhere = constant("a", active=True), constant("a"), constant("b", True)
        session.add_all([first, second, elsewhere])
        session.commit()
        mark_active(session, "a", second.id)
        # The rows in the session see the change before the commit (the route returns one).
        assert (first.active, second.active, elsewhere.active) == (False, True, True)
        session.commit()
        assert active_policy_id(session, "a") == second.id
        assert active_policy_id(session, "b") == elsewhere.id
        assert active_policy_id(session, "c") is None
    engine.dispose()
