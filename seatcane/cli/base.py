"""What every command shares: the app class whose commands turn an error the user caused
(any :class:`SeatcaneError`) into one line on standard error and exit status 2, and the
common options."""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer

from seatcane_common.errors import SeatcaneError

USAGE_ERROR = 2
Command = TypeVar("Command", bound=Callable[..., Any])


def fail(exc: Exception) -> typer.Exit:
    """Report a user's error; raise what this returns."""
    typer.echo(f"error: {exc}", err=True)
    return typer.Exit(USAGE_ERROR)


def launch(command: Command) -> Command:
    """The command, with an error the user caused reported and exit status 2; anything else
    is a bug and keeps its traceback."""
    @functools.wraps(command)
    def run(*args: Any, **kwargs: Any) -> Any:
        try:
            return command(*args, **kwargs)
        except SeatcaneError as exc:
            raise fail(exc) from exc

    return run  # type: ignore[return-value]


class App(typer.Typer):
    """A typer app whose every command runs through :func:`launch`."""

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault("no_args_is_help", True)
        kwargs.setdefault("pretty_exceptions_enable", False)
        super().__init__(**kwargs)

    def command(self, *args: Any, **kwargs: Any) -> Callable[[Command], Command]:
        register = super().command(*args, **kwargs)

        def decorator(function: Command) -> Command:
            register(launch(function))
            return function

        return decorator


def floats(text: str | None, count: int, option: str) -> tuple[float, ...] | None:
    """``"x,y,..."`` → ``count`` finite numbers (None when the option was not given)."""
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise SeatcaneError(f"{option} must be {count} numbers, like "
                            f"{','.join(['1.0'] * count)}") from None
    if len(values) != count:
        raise SeatcaneError(f"{option} must be {count} comma-separated numbers")
    if not all(value == value and abs(value) != float("inf") for value in values):
        raise SeatcaneError(f"{option} must be finite numbers, got {text!r}")
    return values


ConfigOption = Annotated[Path | None, typer.Option(
    "--config", help="A YAML configuration (a run's saved config.yaml reproduces it).")]
VenueOption = Annotated[str, typer.Option(help="Built-in venue name or a venue YAML file.")]
SeedOption = Annotated[int | None, typer.Option(
    help="Random seed of the run (default: the configuration's).")]
JsonOption = Annotated[Path | None, typer.Option("--json", help="Write the figures here.")]
