"""How every ``seatcane`` command reports an error the user caused: one line, exit status 2."""

from __future__ import annotations

import typer

USAGE_ERROR = 2


def fail(exc: Exception) -> typer.Exit:
    typer.echo(f"error: {exc}", err=True)
    return typer.Exit(USAGE_ERROR)
