"""``python -m seatcane.cli``."""

from seatcane.cli import main

main()
