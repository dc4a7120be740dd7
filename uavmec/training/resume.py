"""What a checkpoint must hold beyond the learner for a resumed run to be the uninterrupted one.

The training loop (:func:`uavmec.training.loop.train`) checkpoints at the end of an
iteration, usually mid-episode. What the rest of the run depends on, besides the
learner (networks, targets, optimizers, counters) and the history, is

* the replay buffer: its filled rows and its writer's cursor (:func:`replay_state`);
* the collector: its progress counters and its *carrier*, the envs' last
  observations, with which the next batch starts (:func:`collector_state`);
* the env batch mid-episode: its internal state and its generator
  (:meth:`~uavmec.env.two_hop.TwoHopAoIEnv.runtime_state`);
* the n-step transform's held-back frames, the exploration noise's σ, the episode
  tracker's running returns, and the torch (CPU and CUDA), NumPy and Python RNGs
  (:func:`rng_state`).

Each pair here reads one of those and puts it back. TorchRL's own ``state_dict``
is used where it exists (the replay buffer, the collector's counters); the
collector's carrier and the n-step buffer are runtime state that TorchRL does not
serialise, read here from their (private) attributes.
"""

from __future__ import annotations

import random
from typing import Any, Mapping

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.collectors import Collector
from torchrl.data import TensorDictReplayBuffer
from torchrl.envs.transforms import MultiStepTransform

__all__ = ["replay_state", "load_replay_state", "collector_state", "load_collector_state",
           "multistep_state", "load_multistep_state", "rng_state", "load_rng_state"]


def replay_state(buffer: TensorDictReplayBuffer) -> dict[str, Any]:
    """``buffer.state_dict()`` with the storage cut to its filled rows.

    A ``LazyTensorStorage`` allocates ``buffer_size`` rows on its first write, and its
    ``state_dict`` holds them all; only the first ``len(buffer)`` are data (rows are
    written in order and, once full, overwritten in place), so only those are kept.
    """
    state = buffer.state_dict()
    n = len(buffer)
    state["_storage"] = {"rows": buffer.storage[:n].clone() if n else None, "_len": n}
    return state


def load_replay_state(buffer: TensorDictReplayBuffer, state: Mapping[str, Any], *,
                      device: str | torch.device = "cpu") -> None:
    """Refill an empty ``buffer`` from :func:`replay_state`: the same rows, cursor and counters."""
    if len(buffer):
        raise ValueError("load_replay_state needs an empty replay buffer")
    state = dict(state)
    rows = state.pop("_storage")["rows"]
    if rows is not None:
        buffer.extend(rows.to(device))  # allocates the full storage and writes rows 0..n-1
    state["_storage"] = buffer.storage.state_dict()
    buffer.load_state_dict(state)  # the writer's cursor (if the buffer had wrapped), counters


def collector_state(collector: Collector) -> dict[str, Any]:
    """The collector's counters (``state_dict`` without policy and env) and its carrier."""
    state = dict(collector.state_dict())
    state.pop("policy_state_dict", None)
    state.pop("env_state_dict", None)
    state["carrier"] = collector._carrier.clone()
    return state


def load_collector_state(collector: Collector, state: Mapping[str, Any], *,
                         device: str | torch.device = "cpu") -> None:
    """Put :func:`collector_state` back into a freshly built ``collector`` (before iterating)."""
    state = dict(state)
    carrier = state.pop("carrier")
    collector.load_state_dict(state, strict=False)  # frames, iterations, trajectory-id pool
    # TorchRL restarts trajectories on load (it cannot know the env's runtime state); the
    # env is restored too, so the carrier and the trajectory ids continue instead
    collector._carrier.update(carrier.to(device))
    if "traj_pool" in state:
        collector._traj_pool.load_state_dict(state["traj_pool"])


def multistep_state(multistep: MultiStepTransform | None) -> TensorDictBase | None:
    """The frames the n-step transform holds back until the next batch (``None`` if none)."""
    if multistep is None or multistep._buffer is None:
        return None
    return multistep._buffer.clone()


def load_multistep_state(multistep: MultiStepTransform | None, state: TensorDictBase | None, *,
                         device: str | torch.device = "cpu") -> None:
    if multistep is not None:
        multistep._buffer = None if state is None else state.to(device)


def rng_state(device: str | torch.device = "cpu") -> dict[str, Any]:
    """Torch's global CPU (and, on a CUDA run, CUDA) generator, NumPy's and Python's."""
    state = {"torch": torch.get_rng_state(), "numpy": np.random.get_state(),
             "python": random.getstate()}
    if torch.device(device).type == "cuda":
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def load_rng_state(state: Mapping[str, Any]) -> None:
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])
    if "cuda" in state:
        torch.cuda.set_rng_state_all(state["cuda"])
