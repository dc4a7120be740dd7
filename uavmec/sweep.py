"""``python -m uavmec.sweep``: the sweep task app, kept at this name for users; the code is
:mod:`uavmec.apps.sweep`."""

from uavmec.apps.sweep import main

__all__ = ["main"]

if __name__ == "__main__":
    main()
