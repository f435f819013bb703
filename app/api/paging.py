"""Paged lists: the `limit` and `offset` query parameters and the page they select, with the total.

Each list has its own maximum page size (docs/api.md), sized by how large one of its items is.
No `from __future__ import annotations` here: FastAPI must see the Query annotations of
`paging`, which close over its `maximum`, as objects rather than strings.
"""

from dataclasses import dataclass
from typing import Annotated, Any, Generic, TypeVar

from fastapi import Depends, Query
from pydantic import BaseModel

from app.api.schemas import MAX_ID

T = TypeVar("T")


class Page(BaseModel, Generic[T]):
    """One page of a list: `items` from position `offset`, at most `limit`, of `total` in all."""

    items: list[T]
    total: int
    limit: int
    offset: int


@dataclass(frozen=True)
class PageParams:
    limit: int
    offset: int

    @property
    def window(self) -> dict[str, int]:
        """As keyword arguments of queries.page."""
        return {"offset": self.offset, "limit": self.limit}

    def page(self, items: list[Any], total: int) -> Page[Any]:
        return Page[Any](items=items, total=total, limit=self.limit, offset=self.offset)


def paging(default: int, maximum: int) -> Any:
    """A dependency type reading `limit` (1..maximum, default) and `offset` (≥ 0) from the query."""

    def page_params(
        limit: Annotated[int, Query(ge=1, le=maximum, description="items per page")] = default,
        offset: Annotated[int, Query(ge=0, le=MAX_ID, description="items skipped")] = 0,
    ) -> PageParams:
        return PageParams(limit, offset)

    return Annotated[PageParams, Depends(page_params)]


def rig_filter(description: str) -> Any:
    """A list's `rig` query parameter: a name up to 64 characters without NUL, which PostgreSQL
    cannot compare (an error, where a name no rig has finds nothing)."""
    return Annotated[
        str | None, Query(max_length=64, pattern=r"^[^\x00]*$", description=description)
    ]
