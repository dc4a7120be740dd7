"""``python -m uavmec.train``: the training app, kept at this name for users; the code is
:mod:`uavmec.apps.train`."""

from uavmec.apps.train import main
from uavmec.cli import run_app

__all__ = ["main"]

if __name__ == "__main__":
    run_app(main, "train")
