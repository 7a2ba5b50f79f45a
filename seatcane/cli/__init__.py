"""The ``seatcane`` command line: one app, a thin layer over the library, one module per
command group (``session``: demo, run, live, replay; ``sim``; ``slam``; ``plans``: nav, social;
``tools``: detect, models, haptics; ``study``).

Errors a user can cause (a bad venue file, a missing file, a bad option) print one clear
message and exit with status 2 (``base.App``); anything else is a bug and keeps its
traceback. Every command imports what it needs when it runs: ``seatcane --help`` loads no
GTSAM, Open3D, OMPL or study.
"""

from __future__ import annotations

import logging
import sys
from typing import Annotated

import typer

from seatcane.cli import plans, session, sim, slam, study, tools
from seatcane.cli.base import App

app = App(add_completion=False,
          help="Perceptive robotic cane: find a socially preferred seat and get there.")
app.command()(session.demo)
app.command()(session.run)
app.command()(session.live)
app.command()(session.replay)
app.command()(tools.detect)
app.command()(tools.models)
app.command("tum-to-db3")(tools.tum_to_db3)
app.add_typer(sim.app, name="sim")
app.add_typer(slam.app, name="slam")
app.add_typer(plans.nav_app, name="nav")
app.add_typer(plans.social_app, name="social")
app.add_typer(tools.haptics_app, name="haptics")
app.add_typer(study.app, name="study")


@app.callback()
def _main(verbose: Annotated[bool, typer.Option("--verbose", "-v", help="Log progress.")]
          = False) -> None:
    logging.basicConfig(level=logging.INFO if verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")


def silence_exit_noise() -> None:
    """Send standard error to /dev/null for the interpreter's teardown: OMPL's nanobind
    bindings print "leaked instances" reports there at exit, harmless and alarming."""
    import os

    sys.stdout.flush()
    sys.stderr.flush()
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 2)
    os.close(devnull)


def main() -> None:
    """Console entry point."""
    try:
        app()
    except KeyboardInterrupt:  # pragma: no cover - interactive
        sys.exit(130)
    except SystemExit:
        raise
    except BaseException:
        # A bug: its traceback is printed now, as standard error closes below.
        sys.excepthook(*sys.exc_info())
        sys.exit(1)
    finally:
        silence_exit_noise()


__all__ = ["app", "main", "silence_exit_noise"]
