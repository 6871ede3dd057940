"""The error of a check that knows which fields it concerns (re-exported by
:mod:`ffntsm_cli.config.models`)."""

from __future__ import annotations


class FieldErrors(ValueError):
    """Errors of a cross-field check, each with the path of the field it concerns.

    Pydantic keeps the exception in the error's ``ctx``, so the loader can point at the field
    (and its line) instead of the document root.
    """

    def __init__(self, items: list[tuple[tuple, str]]):
        self.items = items
        super().__init__("; ".join(".".join(map(str, p)) + ": " + m for p, m in items))


def error_items(exc) -> list[tuple[tuple, str]]:
    """The ``(path, message)`` of every error of a pydantic ``ValidationError``, the items of a
    :class:`FieldErrors` raised inside it under the path where it was raised."""
    items = []
    for err in exc.errors(include_url=False):
        ctx = (err.get("ctx") or {}).get("error")
        if isinstance(ctx, FieldErrors):
            items += [(tuple(err["loc"]) + tuple(p), m) for p, m in ctx.items]
        else:
            items.append((tuple(err["loc"]), err["msg"].removeprefix("Value error, ")))
    return items
