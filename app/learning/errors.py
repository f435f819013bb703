"""The error a fit raises for an input it cannot use, naming the input."""

from __future__ import annotations


class FitInputError(ValueError):
    """A fit's input is unusable: `field` is the parameter of `fit_model` it is about
    ("transitions", "n_states", "seeds", "method", "rest_features", "costs"), so that a caller
    can blame its own field for it (the API its request's) without reading the message."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(field, message)  # both in args, so it crosses a process boundary
        self.field = field

    def __str__(self) -> str:
        return self.args[1]
