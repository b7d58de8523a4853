"""``python -m setmembership``: the command-line tool (:mod:`setmembership.cli`)."""

from .cli import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
