"""Hydra launcher plugin of ``conf/hydra/launcher/slurm.yaml`` (Hydra finds launchers only
under the ``hydra_plugins`` namespace; the logic is in :mod:`uavmec.sweeps.cluster`)."""
