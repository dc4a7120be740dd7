"""``python -m uavmec.evaluate``: the evaluation app, kept at this name for users; the code
is :mod:`uavmec.apps.evaluate`."""

from uavmec.apps.evaluate import main
from uavmec.cli import run_app

__all__ = ["main"]

if __name__ == "__main__":
    run_app(main, "evaluate")
