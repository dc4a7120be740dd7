"""``TwoHopAoIEnv``: the batched two-hop UAV-MEC environment (SPEC §1–§9) as a TorchRL EnvBase.

One step simulates one slot for every environment of the batch at once; there
is no Python loop over environments (only over M in the collision rule). The
step follows SPEC §9 "Order of one step"; the physics is in :mod:`uavmec.physics`.
"""

from __future__ import annotations

from typing import Any, Mapping

import torch
from tensordict import TensorDict, TensorDictBase
from torch import Tensor
from torchrl.data import Binary, Bounded, Composite, Unbounded
from torchrl.envs import EnvBase

from uavmec.env.action_sampler import ACTIONS, CounterStream
from uavmec.env.cpu_kernel import CpuKernelSlot
from uavmec.env.config import FINISH_TOL, KB_BITS, ConfigError, EnvConfig
from uavmec.env.observations import backlogs, bs_observation, global_state, uav_observation
from uavmec.env.state import (STAGE_BS_COMPUTE, STAGE_FORWARD, STAGE_UAV_COMPUTE, STAGE_UPLOAD,
                              EnvState)
from uavmec.physics import (allocate_subcarriers, bs_cpu_shares, channel_gain, fifo_service,
                            hop1_match, hop1_rates, hop2_rates, horizontal_distance, move_uavs,
                            nearest_uav, sic_interference, split_power, uav_bs_distance)

INFO_KEYS = ("aoi_uav", "aoi_bs", "delivered", "uav_pos", "collisions")
OBSERVATION_KEYS = ("uav.observation", "bs.observation", "state")
"""The flat keys (:meth:`TwoHopAoIEnv.step_tensors`) that ``obs_dtype`` applies to."""
OBS_DTYPES: dict[str, torch.dtype] = {"float32": torch.float32, "float16": torch.float16,
                                      "bfloat16": torch.bfloat16}
"""Accepted ``obs_dtype`` values, by name."""


def check_compile_slot(compile_slot: bool) -> bool:
    """``compile_slot`` as a bool (``True``: the C++ kernel of :mod:`uavmec.env.cpu_kernel`),
    or :class:`ConfigError` naming ``compile_slot`` for anything but ``True`` and ``False``."""
    if compile_slot is True or compile_slot is False:
        return compile_slot
    raise ConfigError("compile_slot", "must be true (the C++ CPU kernel) or false (eager), "
                                      f"got {compile_slot!r}")


RNGS = ("torch", "splitmix64")
"""The env's generators (``rng``): torch's (``torch.Generator``, the default) or a
counter-based SplitMix64 stream (:class:`~uavmec.env.action_sampler.CounterStream`)."""


def env_rng(value: str, device: torch.device) -> torch.Generator | CounterStream:
    """The generator ``rng`` names, or :class:`ConfigError` naming ``rng``."""
    if value == "torch":
        return torch.Generator(device=device)
    if value == "splitmix64":
        return CounterStream()
    raise ConfigError("rng", f"must be one of {list(RNGS)}, got {value!r}")


def observation_dtype(value: torch.dtype | str) -> torch.dtype:
    """``value`` as one of :data:`OBS_DTYPES`, or :class:`ConfigError` naming ``obs_dtype``."""
    if isinstance(value, str) and value.removeprefix("torch.") in OBS_DTYPES:
        return OBS_DTYPES[value.removeprefix("torch.")]
    if isinstance(value, torch.dtype) and value in OBS_DTYPES.values():
        return value
    raise ConfigError("obs_dtype", f"must be one of {sorted(OBS_DTYPES)} (a name or a "
                                   f"torch.dtype), got {value!r}")


class TwoHopAoIEnv(EnvBase):
    """Multi-UAV two-hop MEC with AoI at the UAV and BS tiers (SPEC §9 layout).

    Groups ``"uav"`` (M agents) and ``"bs"`` (1 agent), a global ``"state"``, and
    ``"info"`` entries (the SPEC §9 ones plus what heuristics and tests read:
    ``dev_pos``, ``stage``, ``owner``, ``hop1_uav``, ``hop2_alloc``, ``hop2_power_w``,
    ``hop2_bits``, ``uav_backlog_cycles``, ``hop2_backlog_bits``, ``bs_backlog_cycles``).

    Args:
        cfg: the scenario.
        batch_size: ``()`` or ``(B,)`` (any shape works).
        seed: RNG seed; ``None`` draws one from torch's global RNG.
        device: torch device.
        validate_actions: check action shapes and finiteness every step (a host sync on CUDA).
        compile_slot: the fast mode: the whole step (slot simulation, observations,
            rewards, done flags: :meth:`step_tensors`) by the C++ loop over environments
            of :mod:`uavmec.env.cpu_kernel`, and the output TensorDict built without
            per-step checks. Same AoI, rewards and observations as eager
            (``tests/test_env_fast.py``, ``tests/test_env_cpu_kernel.py``); the first step
            builds the kernel (a C++ compiler and ninja are needed; the build is cached).
            CPU only, at most :data:`~uavmec.env.cpu_kernel.MAX_UAVS` UAVs, on torch
            :data:`~uavmec.env.cpu_kernel.VERIFIED_TORCH`: elsewhere, or for anything but
            ``True``/``False``, :class:`ConfigError` naming ``compile_slot``. Not named
            ``compile``: TorchRL's EnvBase takes that keyword to compile the whole
            ``step_and_maybe_reset``, TensorDict plumbing included.
        obs_dtype: floating dtype of the observations and the global state
            (``("uav", "observation")``, ``("bs", "observation")``, ``"state"``):
            ``torch.float32`` (default), ``torch.float16`` or ``torch.bfloat16`` (or their
            names). The dynamics, AoI, rewards and info stay float32; the observations
            are the float32 ones rounded once, at the output (half the bytes per stored
            observation; relative error ≤ 2⁻¹¹ for float16, ≤ 2⁻⁸ for bfloat16, every
            entry being O(1), far below float16's 65504). The project's actors and
            critics run float32: cast a stored batch back (``.float()``) before a loss.
        rng: the generator of the env's own draws (positions, tasks, fading):
            ``"torch"`` (default; a ``torch.Generator`` on ``device``, what every recorded
            result used) or ``"splitmix64"`` (a counter-based SplitMix64 stream,
            :class:`~uavmec.env.action_sampler.CounterStream`: the same distributions,
            ≈ 10× cheaper on the CPU and parallel, and the same random numbers on every
            device for a seed; the two give different episodes for one seed). Anything else
            raises :class:`ConfigError` naming ``rng``. :meth:`rand_action` draws from its
            own SplitMix64 stream either way.

    Examples:
        >>> from uavmec import make_env
        >>> env = make_env(batch_size=(8,), seed=1)
        >>> td = env.rollout(5)
        >>> td["next", "info", "aoi_bs"].shape
        torch.Size([8, 5, 15])
    """

    batch_locked = True

    def __init__(self, cfg: EnvConfig, *, batch_size: tuple[int, ...] | int | torch.Size = (),
                 seed: int | None = None, device: str | torch.device = "cpu",
                 validate_actions: bool = True, compile_slot: bool = False,
                 obs_dtype: torch.dtype | str = torch.float32, rng: str = "torch") -> None:
        if isinstance(batch_size, int):
            batch_size = (batch_size,)
        compile_slot = check_compile_slot(compile_slot)
        obs_dtype = observation_dtype(obs_dtype)
        generator = env_rng(rng, torch.device(device))
        super().__init__(device=device, batch_size=torch.Size(batch_size))
        self.obs_dtype = obs_dtype
        cfg.validate()
        self.cfg = cfg
        self.validate_actions = validate_actions
        self.dtype = torch.float32
        self._bs_xy = (cfg.area_m / 2.0, cfg.area_m / 2.0)
        self._make_specs()
        self.rng = generator  # positions, tasks, fading (not rand_action's actions)
        if seed is None:
            seed = int(torch.randint(0, 2**31 - 1, (1,)).item())
        self._set_seed(seed)
        self._state: EnvState | None = None
        self._info: dict[str, Tensor] | None = None
        # the fast mode's slot (the C++ kernel), or None: the eager reference, _transition
        self._kernel = (CpuKernelSlot(cfg, bs_xy=self._bs_xy, obs_dtype=obs_dtype,
                                      device=self.device) if compile_slot else None)

    # ------------------------------------------------------------------ specs
    def _make_specs(self) -> None:
        c = self.cfg
        m, k, l_ = c.num_uavs, c.num_devices, c.hop2_subcarriers
        f32, i64 = torch.float32, torch.int64
        dev = self.device

        def unb(*shape: int, dtype: torch.dtype = f32) -> Unbounded:
            return Unbounded(shape=shape, dtype=dtype, device=dev)

        def flag(*shape: int) -> Binary:
            return Binary(n=shape[-1], shape=shape, dtype=torch.bool, device=dev)

        info = Composite(
            aoi_uav=unb(k), aoi_bs=unb(k), delivered=flag(k), uav_pos=unb(m, 2),
            collisions=flag(m), dev_pos=unb(k, 2), stage=unb(k, dtype=i64),
            owner=unb(k, dtype=i64), hop1_uav=unb(k, dtype=i64), hop2_alloc=flag(m, l_),
            hop2_power_w=unb(m, l_), hop2_bits=unb(m), uav_backlog_cycles=unb(m),
            hop2_backlog_bits=unb(m), bs_backlog_cycles=unb(m), shape=(), device=dev,
        )
        obs = self.obs_dtype
        self.full_observation_spec_unbatched = Composite(
            uav=Composite(observation=unb(m, c.uav_obs_dim, dtype=obs), shape=(m,), device=dev),
            bs=Composite(observation=unb(1, c.bs_obs_dim, dtype=obs), shape=(1,), device=dev),
            state=unb(c.state_dim, dtype=obs), info=info, shape=(), device=dev,
        )
        self.full_action_spec_unbatched = Composite(
            uav=Composite(action=Bounded(-1.0, 1.0, shape=(m, c.uav_action_dim), dtype=f32,
                                         device=dev), shape=(m,), device=dev),
            bs=Composite(action=Bounded(-1.0, 1.0, shape=(1, c.bs_action_dim), dtype=f32,
                                        device=dev), shape=(1,), device=dev),
            shape=(), device=dev,
        )
        self.full_reward_spec_unbatched = Composite(
            uav=Composite(reward=unb(m, 1), shape=(m,), device=dev),
            bs=Composite(reward=unb(1, 1), shape=(1,), device=dev), shape=(), device=dev,
        )
        done = {key: Binary(n=1, shape=(1,), dtype=torch.bool, device=dev)
                for key in ("done", "terminated", "truncated")}
        self.full_done_spec_unbatched = Composite(
            uav=Composite({key: Binary(n=1, shape=(m, 1), dtype=torch.bool, device=dev)
                           for key in done}, shape=(m,), device=dev),
            bs=Composite({key: Binary(n=1, shape=(1, 1), dtype=torch.bool, device=dev)
                          for key in done}, shape=(1,), device=dev),
            **done, shape=(), device=dev,
        )

    # ------------------------------------------------------------------- seed
    def _set_seed(self, seed: int | None) -> None:
        if seed is None:
            seed = int(torch.randint(0, 2**31 - 1, (1,)).item())
        self.rng.manual_seed(int(seed))
        self._seed = int(seed)
        self._action_rng = CounterStream(int(seed), ACTIONS)  # rand_action's stream

    @property
    def group_map(self) -> dict[str, list[str]]:
        """The agents of each group, by name, as TorchRL's multi-agent envs expose them
        (``MarlGroupMapType``; what BenchMARL's tasks read): ``{"uav": ["uav_0", …,
        "uav_{M-1}"], "bs": ["bs_0"]}``, in the order of the groups' agent dimension."""
        return {"uav": [f"uav_{i}" for i in range(self.cfg.num_uavs)], "bs": ["bs_0"]}

    @property
    def rng_name(self) -> str:
        """Which of :data:`RNGS` ``self.rng`` is."""
        return "splitmix64" if isinstance(self.rng, CounterStream) else "torch"

    def rand_action(self, tensordict: TensorDictBase | None = None) -> TensorDictBase:
        """Uniform random actions over the action box [−1, 1), for every env of the batch.

        TorchRL's ``EnvBase.rand_action`` semantics (the actions written into
        ``tensordict``, or a new one), drawn from the env's own counter-based SplitMix64
        stream (:mod:`uavmec.env.action_sampler`, seeded by :meth:`set_seed`), not from
        torch's generator: ≈ 10× faster on the CPU (0.23 against 2.0 ms for B = 4096 on
        one core), the same numbers on every device and whether or not the C++ sampler is
        built. The UAV actions ``[*B, M, A_U]`` take the stream's next ``B·M·A_U`` numbers,
        then the BS actions ``[*B, 1, A_B]``; the slot's randomness still comes from
        ``self.rng``, so a random-action rollout's dynamics are unchanged by this method.
        ``self.full_action_spec.rand()`` still draws from torch's generator.
        """
        batch = self.batch_size
        if tensordict is None:
            tensordict = TensorDict({}, batch_size=batch, device=self.device)
        elif tensordict.batch_size != batch:
            raise RuntimeError(f"rand_action: tensordict batch size {tuple(tensordict.batch_size)}"
                               f" is not the env's {tuple(batch)}")
        c, rng, device = self.cfg, self._action_rng, self.device
        tensordict.set(("uav", "action"),
                       rng.rand((*batch, c.num_uavs, c.uav_action_dim), device=device,
                                low=-1.0, high=1.0))
        tensordict.set(("bs", "action"),
                       rng.rand((*batch, 1, c.bs_action_dim), device=device, low=-1.0, high=1.0))
        return tensordict

    # ------------------------------------------------------------------ draws
    def _rand(self, shape: tuple[int, ...]) -> Tensor:
        """Uniforms in [0, 1) from the env's generator (``rng``), float32 on its device."""
        if isinstance(self.rng, CounterStream):
            return self.rng.rand(shape, device=self.device)
        return torch.rand(shape, generator=self.rng, device=self.device, dtype=self.dtype)

    def _uniform(self, shape: tuple[int, ...], lo: float, hi: float) -> Tensor:
        return lo + (hi - lo) * self._rand(shape)

    def _draw_tasks(self, shape: tuple[int, ...]) -> tuple[Tensor, Tensor]:
        return self._tasks_from_uniform(self._rand((*shape, 2)))

    def _tasks_from_uniform(self, u: Tensor) -> tuple[Tensor, Tensor]:
        """D_k ~ U[task_data_kb]·8192 bits and C_k ~ U[task_cycles] from uniforms ``[..., 2]``."""
        (d_lo, d_hi), (c_lo, c_hi) = self.cfg.task_data_kb, self.cfg.task_cycles
        data = d_lo * KB_BITS + (d_hi - d_lo) * KB_BITS * u[..., 0]
        return data, c_lo + (c_hi - c_lo) * u[..., 1]

    def _draw_uavs(self) -> Tensor:
        """UAV start positions, uniform, redrawn per env until all pairs ≥ D_min apart."""
        c, bs = self.cfg, tuple(self.batch_size)
        if c.layout.uavs is not None:
            xy = torch.tensor(c.layout.uavs, dtype=self.dtype, device=self.device)
            return xy.expand(*bs, c.num_uavs, 2).clone()
        xy = self._uniform((*bs, c.num_uavs, 2), 0.0, c.area_m)
        eye = torch.eye(c.num_uavs, dtype=torch.bool, device=self.device)
        for _ in range(10_000):  # rejection rounds, all envs at once
            bad = ((horizontal_distance(xy, xy) < c.min_separation_m) & ~eye).flatten(-2).any(-1)
            if not bool(bad.any()):
                return xy
            fresh = self._uniform((*bs, c.num_uavs, 2), 0.0, c.area_m)
            xy = torch.where(bad[..., None, None], fresh, xy)
        raise RuntimeError("could not place UAVs min_separation_m apart; the area is too small")

    def _fresh_state(self) -> EnvState:
        c, bs = self.cfg, tuple(self.batch_size)
        m, k, l_ = c.num_uavs, c.num_devices, c.hop2_subcarriers
        if c.layout.devices is not None:
            dev_xy = torch.tensor(c.layout.devices, dtype=self.dtype, device=self.device)
            dev_xy = dev_xy.expand(*bs, k, 2).clone()
        else:
            dev_xy = self._uniform((*bs, k, 2), 0.0, c.area_m)
        uav_xy = self._draw_uavs()
        data, cycles = self._draw_tasks((*bs, k))
        zeros_k = torch.zeros((*bs, k), dtype=torch.long, device=self.device)
        return EnvState(
            t=torch.zeros(bs, dtype=torch.long, device=self.device),
            uav_xy=uav_xy, uav_vel=torch.zeros_like(uav_xy), dev_xy=dev_xy,
            stage=zeros_k.clone(), remaining=data.clone(), entry_work=data.clone(),
            entry_slot=zeros_k.clone(), owner=torch.full_like(zeros_k, -1),
            data_bits=data, cycles=cycles, gen_slot=zeros_k.clone(),
            upload_gen=zeros_k.clone(), deliver_gen=zeros_k.clone(),
            hop2_gain=torch.zeros((*bs, m, l_), dtype=self.dtype, device=self.device),
            hop2_interference=torch.zeros((*bs, m, l_), dtype=self.dtype, device=self.device),
        )

    # ------------------------------------------------------------------ reset
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        fresh = self._fresh_state()
        mask = self._reset_mask(tensordict)
        if self._state is None or mask is None:
            state = fresh
            info = self._empty_info(state)
        else:
            state = self._state.where(mask, fresh)
            fresh_info = self._empty_info(state)
            info = {key: torch.where(mask.reshape(mask.shape + (1,) * (v.dim() - mask.dim())),
                                     fresh_info[key], v) for key, v in self._info.items()}
        self._state, self._info = state, info
        out = self._observe(state, info)
        false = torch.zeros((*self.batch_size, 1), dtype=torch.bool, device=self.device)
        self._write_done(out, false, false)
        return out

    def _reset_mask(self, tensordict: TensorDictBase | None) -> Tensor | None:
        """``[*B]`` bool from a ``"_reset"`` entry (root or per group), or None for all."""
        if tensordict is None:
            return None
        for key in ("_reset", ("uav", "_reset"), ("bs", "_reset")):
            r = tensordict.get(key, None)
            if r is not None:
                r = r.to(torch.bool)
                while r.dim() > len(self.batch_size):
                    r = r.any(-1)
                return r
        return None

    def _empty_info(self, s: EnvState) -> dict[str, Tensor]:
        c, bs = self.cfg, tuple(self.batch_size)
        m, k, l_ = c.num_uavs, c.num_devices, c.hop2_subcarriers
        f = torch.zeros
        b1, b2, b3 = backlogs(c, s)
        return {
            "delivered": f((*bs, k), dtype=torch.bool, device=self.device),
            "collisions": f((*bs, m), dtype=torch.bool, device=self.device),
            "hop1_uav": torch.full((*bs, k), -1, dtype=torch.long, device=self.device),
            "hop2_alloc": f((*bs, m, l_), dtype=torch.bool, device=self.device),
            "hop2_power_w": f((*bs, m, l_), dtype=self.dtype, device=self.device),
            "hop2_bits": f((*bs, m), dtype=self.dtype, device=self.device),
            "uav_backlog_cycles": b1, "hop2_backlog_bits": b2, "bs_backlog_cycles": b3,
        }

    # ------------------------------------------------------------------- step
    def _check_actions(self, uav_a: Tensor, bs_a: Tensor) -> None:
        c, bs = self.cfg, tuple(self.batch_size)
        want_u = (*bs, c.num_uavs, c.uav_action_dim)
        want_b = (*bs, 1, c.bs_action_dim)
        if tuple(uav_a.shape) != want_u:
            raise ValueError(f"('uav', 'action') must have shape {list(want_u)} "
                             f"[*batch, num_uavs, 2 + K + 1 + L + 1], got {list(uav_a.shape)}")
        if tuple(bs_a.shape) != want_b:
            raise ValueError(f"('bs', 'action') must have shape {list(want_b)} "
                             f"[*batch, 1, M·L + M], got {list(bs_a.shape)}")
        for name, a in (("('uav', 'action')", uav_a), ("('bs', 'action')", bs_a)):
            # min and max are finite iff every entry is (NaN propagates): one pass, no
            # bool tensor (6x faster than isfinite(a).all() at B = 4096)
            if a.numel() and not bool(torch.isfinite(torch.stack(torch.aminmax(a))).all()):
                raise ValueError(f"{name} contains NaN or infinite values")

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        flat = self.step_tensors(tensordict.get(("uav", "action")),
                                 tensordict.get(("bs", "action")))
        truncated = flat.pop("truncated")
        if self._kernel is not None:
            return self._to_tensordict_unchecked(flat, torch.zeros_like(truncated), truncated)
        out = self._to_tensordict(flat)
        self._write_done(out, torch.zeros_like(truncated), truncated)
        return out

    def _step_proc_data(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        """TorchRL's per-step post-processing, skipped in the fast mode.

        ``EnvBase.step`` reshapes each reward to its spec's shape and completes missing
        done entries; the fast mode's output (:meth:`_to_tensordict_unchecked`) already
        holds every reward and done entry in its spec's shape, so that is a no-op that
        cost ≈ 0.08 ms per step (≈ 1/6 of a fast step at B = 1 and 64; docs/performance.md).
        ``tests/test_env_specs.py`` holds the output equal to TorchRL's processed one. With
        ``run_type_checks`` on, TorchRL's processing runs.
        """
        if self._kernel is not None and not self.run_type_checks:
            return next_tensordict
        return super()._step_proc_data(next_tensordict)

    def step_tensors(self, uav_action: Tensor, bs_action: Tensor) -> dict[str, Tensor]:
        """One slot without TensorDict plumbing: the lean path of :meth:`step`.

        Same state update, RNG use and values as ``step`` (which calls it); for
        single-env loops (the Gymnasium facade) where TensorDict construction and
        TorchRL's per-step bookkeeping cost more than the slot itself. No auto-reset.

        Args:
            uav_action: ``[*B, M, 2+K+1+L+1]`` raw UAV actions in [−1, 1].
            bs_action: ``[*B, 1, M·L+M]`` raw BS action in [−1, 1].

        Returns:
            Flat dict: ``"uav.observation"``, ``"bs.observation"``, ``"state"``,
            ``"uav.reward"``, ``"bs.reward"``, ``"info.<key>"`` for every info entry
            and ``"truncated"`` ``[*B, 1]`` (never terminated).

        Examples:
            >>> from uavmec import make_env
            >>> env = make_env(seed=0)
            >>> _ = env.reset()
            >>> a = env.full_action_spec.rand()
            >>> out = env.step_tensors(a["uav", "action"], a["bs", "action"])
            >>> out["info.aoi_bs"].shape, out["truncated"].shape
            (torch.Size([15]), torch.Size([1]))
        """
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        if self.validate_actions:
            self._check_actions(uav_action, bs_action)
        randomness = self.draw_slot_randomness()
        transition = self._transition if self._kernel is None else self._kernel
        state, info, flat = transition(self._state, uav_action.to(self.dtype),
                                       bs_action.to(self.dtype), randomness)
        self._state, self._info = state, info
        return flat

    def draw_slot_randomness(self) -> tuple[Tensor, Tensor]:
        """Uniform draws one slot consumes: fading ``[*B, M, L]``, new tasks ``[*B, K, 2]``."""
        c, bs = self.cfg, tuple(self.batch_size)
        fade_u = (self._rand((*bs, c.num_uavs, c.hop2_subcarriers)) if c.fading
                  else torch.zeros((*bs, c.num_uavs, c.hop2_subcarriers), device=self.device,
                                   dtype=self.dtype))
        return fade_u, self._rand((*bs, c.num_devices, 2))

    def simulate_slot(self, s: EnvState, uav_a: Tensor, bs_a: Tensor,
                      randomness: tuple[Tensor, Tensor] | None = None
                      ) -> tuple[EnvState, dict[str, Tensor]]:
        """Advance every environment by one slot (SPEC §9 "Order of one step").

        A pure function of its inputs: the RNG is consumed only by
        :meth:`draw_slot_randomness`. The reference the C++ kernel of the fast mode
        (:mod:`uavmec.env.cpu_kernel`) is held equal to.

        Args:
            s: state at the start of slot t.
            uav_a: ``[*B, M, 2+K+1+L+1]`` raw UAV actions in [−1, 1].
            bs_a: ``[*B, 1, M·L+M]`` raw BS action in [−1, 1].
            randomness: from :meth:`draw_slot_randomness`; drawn here if None.

        Returns:
            The state at the start of slot t+1 and this step's info tensors (with
            two private entries, ``_hop1_bits`` and ``_covered`` at the new positions,
            which :meth:`_transition` hands to the observation).
        """
        if randomness is None:
            randomness = self.draw_slot_randomness()
        fade_u, task_u = randomness
        c = self.cfg
        m, k, l_ = c.num_uavs, c.num_devices, c.hop2_subcarriers
        uav_a = uav_a.clamp(-1.0, 1.0)
        bs_a = bs_a.clamp(-1.0, 1.0)
        move = uav_a[..., 0:2]
        uav_score = uav_a[..., 2:2 + k]
        power_frac = (uav_a[..., 2 + k] + 1.0) / 2.0
        weights = (uav_a[..., 3 + k:3 + k + l_] + 1.0) / 2.0
        cpu_frac = (uav_a[..., 3 + k + l_] + 1.0) / 2.0
        bs_score = bs_a[..., 0, :m * l_].reshape(*bs_a.shape[:-2], m, l_)
        bs_weight = (bs_a[..., 0, m * l_:] + 1.0) / 2.0
        uav_ids = torch.arange(m, device=self.device)

        # 1. move the UAVs
        uav_xy, blocked = move_uavs(s.uav_xy, move, max_step=c.max_step_m, area=c.area_m,
                                    min_separation=c.min_separation_m)
        uav_vel = (uav_xy - s.uav_xy) / c.max_step_m

        # 2. hop-1 eligibility and matching with the new positions
        _, rate1 = hop1_rates(uav_xy, s.dev_xy, altitude=c.uav_altitude_m, beta0=c.beta0,
                              power=c.device_power_w, noise=c.noise_w,
                              bandwidth=c.hop1_bandwidth_hz, slot=c.slot_s)
        covered = horizontal_distance(uav_xy, s.dev_xy) <= c.coverage_radius_m
        uploading = s.stage == STAGE_UPLOAD
        lock_ok = (s.owner < 0).unsqueeze(-2) | (s.owner.unsqueeze(-2) == uav_ids.unsqueeze(-1))
        eligible = uploading.unsqueeze(-2) & covered & lock_ok
        hop1_uav = hop1_match(uav_score, eligible, num_subcarriers=c.hop1_subcarriers)
        served1 = hop1_uav >= 0
        rate_dev = torch.gather(rate1, -2, hop1_uav.clamp_min(0).unsqueeze(-2)).squeeze(-2)
        owner = torch.where(served1, hop1_uav, s.owner)  # the lock

        # 3. hop-2 allocation, fading, power split, SINR and rates
        holding = s.stage == STAGE_FORWARD
        owner_hot = s.owner.unsqueeze(-2) == uav_ids.unsqueeze(-1)  # [*B, M, K]
        holders = (owner_hot & holding.unsqueeze(-2)).any(-1)
        alloc = allocate_subcarriers(bs_score, holders, noma_users=c.noma_users)
        if c.fading:
            fade = -torch.log1p(-fade_u)  # X ~ Exp(1)
        else:
            fade = torch.ones_like(fade_u)
        dist2 = uav_bs_distance(uav_xy, altitude=c.uav_altitude_m, bs_xy=self._bs_xy,
                                bs_height=c.bs_height_m)
        gain2 = channel_gain(dist2, fade, beta0=c.beta0)
        power2 = split_power(power_frac * c.uav_power_w, weights, alloc)
        _, bits2 = hop2_rates(gain2, power2, alloc, noise=c.noise_w,
                              bandwidth=c.hop2_bandwidth_hz, slot=c.slot_s)
        interference = sic_interference(gain2, power2, alloc)

        # 4. every stage serves its queue as it stood at the start of the slot
        busy3 = (owner_hot & (s.stage == STAGE_BS_COMPUTE).unsqueeze(-2)).any(-1)
        bs_share = bs_cpu_shares(bs_weight, busy3)
        cap_uav = cpu_frac * c.uav_cpu_hz * c.slot_s if c.uav_compute else torch.zeros_like(cpu_frac)
        cap = torch.stack([torch.zeros_like(bits2), cap_uav, bits2,
                           bs_share * c.bs_cpu_hz * c.slot_s], dim=-1)  # [*B, M, stage]
        queued = ~uploading & (s.owner >= 0)
        server = torch.where(queued, s.owner * 4 + s.stage, torch.full_like(s.owner, -1))
        cap_task = torch.gather(cap.flatten(-2), -1, server.clamp_min(0))
        order_key = s.entry_slot * k + torch.arange(k, device=self.device)
        served = fifo_service(s.remaining, server, order_key, cap_task)
        served = torch.where(served1, torch.minimum(rate_dev, s.remaining), served)
        remaining = s.remaining - served

        # 5. transitions at the slot boundary
        finished = remaining <= FINISH_TOL * s.entry_work
        next_slot = s.t + 1
        uploaded = finished & (s.stage == STAGE_UPLOAD)
        delivered = finished & (s.stage == STAGE_BS_COMPUTE)
        lam, mu = c.offload_ratio, c.output_ratio
        if c.uav_compute:
            after_upload = STAGE_UAV_COMPUTE
            fwd_bits = (1.0 - lam) * s.data_bits + mu * lam * s.data_bits
            bs_cycles = (1.0 - lam) * s.cycles
        else:
            after_upload = STAGE_FORWARD
            fwd_bits, bs_cycles = s.data_bits, s.cycles
        new_stage = torch.where(s.stage == STAGE_UPLOAD, torch.full_like(s.stage, after_upload),
                                s.stage + 1)
        work_of_next = torch.stack([s.data_bits, lam * s.cycles, fwd_bits, bs_cycles], dim=-1)
        next_work = torch.gather(work_of_next, -1, new_stage.clamp_max(3).unsqueeze(-1)).squeeze(-1)
        stage = torch.where(finished, new_stage, s.stage)
        entry_work = torch.where(finished, next_work, s.entry_work)
        remaining = torch.where(finished, next_work, remaining)
        entry_slot = torch.where(finished, next_slot.unsqueeze(-1), s.entry_slot)
        upload_gen = torch.where(uploaded, s.gen_slot, s.upload_gen)
        deliver_gen = torch.where(delivered, s.gen_slot, s.deliver_gen)
        # delivered tasks are replaced by new tasks generated at t+1
        new_data, new_cycles = self._tasks_from_uniform(task_u)
        stage = torch.where(delivered, torch.zeros_like(stage), stage)
        data_bits = torch.where(delivered, new_data, s.data_bits)
        cycles = torch.where(delivered, new_cycles, s.cycles)
        remaining = torch.where(delivered, new_data, remaining)
        entry_work = torch.where(delivered, new_data, entry_work)
        gen_slot = torch.where(delivered, next_slot.unsqueeze(-1), s.gen_slot)
        owner = torch.where(delivered, torch.full_like(owner, -1), owner)

        new = EnvState(t=next_slot, uav_xy=uav_xy, uav_vel=uav_vel, dev_xy=s.dev_xy, stage=stage,
                       remaining=remaining, entry_work=entry_work, entry_slot=entry_slot,
                       owner=owner, data_bits=data_bits, cycles=cycles, gen_slot=gen_slot,
                       upload_gen=upload_gen, deliver_gen=deliver_gen, hop2_gain=gain2,
                       hop2_interference=interference)
        b1, b2, b3 = backlogs(c, new)
        info = {"delivered": delivered, "collisions": blocked, "hop1_uav": hop1_uav,
                "hop2_alloc": alloc, "hop2_power_w": power2, "hop2_bits": bits2,
                "uav_backlog_cycles": b1, "hop2_backlog_bits": b2, "bs_backlog_cycles": b3,
                "_hop1_bits": rate1, "_covered": covered}
        return new, info

    # ------------------------------------------------------------ observation
    def observe_tensors(self, s: EnvState, info: dict[str, Tensor], *, reward: bool = False,
                        reuse: dict[str, Tensor] | None = None) -> dict[str, Tensor]:
        """Observations, state, rewards and info of state ``s`` as a flat dict (pure).

        ``reuse``: ``hop1_bits``/``covered`` at the positions of ``s``, if known.
        """
        c = self.cfg
        t = s.t.to(self.dtype).unsqueeze(-1)
        aoi_uav = t - s.upload_gen.to(self.dtype)
        aoi_bs = t - s.deliver_gen.to(self.dtype)
        uav_obs = uav_observation(c, s, aoi_uav, **(reuse or {}))
        bs_obs = bs_observation(c, s, aoi_bs, (info["uav_backlog_cycles"],
                                               info["hop2_backlog_bits"], info["bs_backlog_cycles"]))
        out = {f"info.{k}": v for k, v in info.items()}
        out.update({"info.aoi_uav": aoi_uav, "info.aoi_bs": aoi_bs, "info.uav_pos": s.uav_xy,
                    "info.dev_pos": s.dev_xy, "info.stage": s.stage, "info.owner": s.owner,
                    "uav.observation": uav_obs, "bs.observation": bs_obs,
                    "state": global_state(c, s, aoi_uav, aoi_bs, bs_obs)})
        if self.obs_dtype != self.dtype:  # rounded once, after the state reads bs_obs
            for key in OBSERVATION_KEYS:
                out[key] = out[key].to(self.obs_dtype)
        if reward:
            out["uav.reward"], out["bs.reward"] = self.rewards(s, aoi_uav, aoi_bs,
                                                               info["collisions"])
        return out

    def _transition(self, s: EnvState, uav_a: Tensor, bs_a: Tensor,
                    randomness: tuple[Tensor, Tensor]
                    ) -> tuple[EnvState, dict[str, Tensor], dict[str, Tensor]]:
        """One slot and its observation: a pure function of its inputs (the eager step).

        The hop-1 rates and coverage at the new positions, computed by the slot, are
        reused by the UAV observation (11 % faster at B = 4096). The fast mode's
        :class:`~uavmec.env.cpu_kernel.CpuKernelSlot` gives the same values from its own
        transcription.
        """
        state, info = self.simulate_slot(s, uav_a, bs_a, randomness)
        reuse = {"hop1_bits": info.pop("_hop1_bits"), "covered": info.pop("_covered")}
        flat = self.observe_tensors(state, info, reward=True, reuse=reuse)
        flat["truncated"] = (state.t >= self.cfg.episode_slots).unsqueeze(-1)
        return state, info, flat

    @staticmethod
    def _split_groups(flat: dict[str, Tensor]) -> tuple[dict[str, dict[str, Tensor]],
                                                         dict[str, Tensor]]:
        """``{"uav.x": …, "state": …}`` -> ``({"uav": {"x": …}, "bs": {}, "info": {}}, {"state": …})``."""
        groups: dict[str, dict[str, Tensor]] = {"uav": {}, "bs": {}, "info": {}}
        root: dict[str, Tensor] = {}
        for key, v in flat.items():
            head, _, leaf = key.partition(".")
            if leaf:
                groups[head][leaf] = v
            else:
                root[key] = v
        return groups, root

    def _to_tensordict(self, flat: dict[str, Tensor]) -> TensorDict:
        c, bs = self.cfg, tuple(self.batch_size)
        groups, root = self._split_groups(flat)
        return TensorDict(
            {"uav": TensorDict(groups["uav"], batch_size=(*bs, c.num_uavs)),
             "bs": TensorDict(groups["bs"], batch_size=(*bs, 1)),
             "info": TensorDict(groups["info"], batch_size=bs), **root},
            batch_size=bs, device=self.device,
        )

    def _to_tensordict_unchecked(self, flat: dict[str, Tensor], terminated: Tensor,
                                 truncated: Tensor) -> TensorDict:
        """:meth:`_to_tensordict` plus :meth:`_write_done` without TensorDict's shape checks.

        The fast mode's output: every shape is fixed by the kernel, so the
        per-entry validation of ``TensorDict(...)``/``set`` is skipped.
        """
        c, bs = self.cfg, tuple(self.batch_size)
        groups, root = self._split_groups(flat)
        done = terminated | truncated
        flags = {"done": done, "terminated": terminated, "truncated": truncated}
        m_shape = (*bs, c.num_uavs, 1)
        for key, v in flags.items():
            groups["uav"][key] = v.unsqueeze(-2).expand(m_shape)
            groups["bs"][key] = v.unsqueeze(-2)
        new = TensorDict._new_unsafe
        return new({"uav": new(groups["uav"], batch_size=(*bs, c.num_uavs), device=self.device),
                    "bs": new(groups["bs"], batch_size=(*bs, 1), device=self.device),
                    "info": new(groups["info"], batch_size=bs, device=self.device),
                    **root, **flags}, batch_size=bs, device=self.device)

    def _observe(self, s: EnvState, info: dict[str, Tensor], *, reward: bool = False
                 ) -> TensorDict:
        return self._to_tensordict(self.observe_tensors(s, info, reward=reward))

    def rewards(self, s: EnvState, aoi_uav: Tensor, aoi_bs: Tensor, blocked: Tensor
                ) -> tuple[Tensor, Tensor]:
        """UAV and BS global rewards (SPEC §9): ``[*B, M, 1]``, ``[*B, 1, 1]``.

        ``cfg.uav_reward``: ``voronoi`` averages A^U over the UAV's Voronoi cell
        (all devices if the cell is empty), ``team`` over all devices.
        """
        c = self.cfg
        scale = 1.0 / c.reward_scale_slots
        all_mean = aoi_uav.mean(-1, keepdim=True).expand(*aoi_uav.shape[:-1], c.num_uavs)
        if c.uav_reward == "team":
            mean = all_mean
        else:
            near = nearest_uav(s.uav_xy, s.dev_xy)  # [*B, K]
            member = (near.unsqueeze(-2)
                      == torch.arange(c.num_uavs, device=self.device).unsqueeze(-1))
            member = member.to(self.dtype)  # [*B, M, K]
            count = member.sum(-1)
            own_mean = (member * aoi_uav.unsqueeze(-2)).sum(-1) / count.clamp_min(1.0)
            mean = torch.where(count > 0, own_mean, all_mean)
        r_uav = -scale * mean - c.collision_penalty * blocked.to(self.dtype)
        r_bs = -scale * aoi_bs.mean(-1, keepdim=True)
        return r_uav.unsqueeze(-1), r_bs.reshape(*r_bs.shape[:-1], 1, 1)

    def _write_done(self, td: TensorDictBase, terminated: Tensor, truncated: Tensor) -> None:
        c = self.cfg
        done = terminated | truncated
        for key, v in (("done", done), ("terminated", terminated), ("truncated", truncated)):
            td.set(key, v)
            td.set(("uav", key), v.unsqueeze(-2).expand(*self.batch_size, c.num_uavs, 1))
            td.set(("bs", key), v.unsqueeze(-2))

    # ------------------------------------------------------------- utilities
    @property
    def state(self) -> EnvState:
        """The current internal state (read-only view; for tests and heuristics)."""
        if self._state is None:
            raise RuntimeError("call reset() first")
        return self._state

    def runtime_state(self) -> dict[str, Any]:
        """What the env's future depends on: the batch's state mid-episode, its last info
        and its generator (for a training checkpoint; ``state_dict`` is nn.Module's)."""
        return {"state": None if self._state is None else self._state.as_dict(),
                "info": None if self._info is None else dict(self._info),
                "rng": self.rng.get_state(), "rng_name": self.rng_name}

    def load_runtime_state(self, snapshot: Mapping[str, Any]) -> None:
        """Restore :meth:`runtime_state` (from any device's run) on this env's device."""
        state, info = snapshot["state"], snapshot["info"]
        rng = snapshot.get("rng_name", "torch")
        if rng != self.rng_name:
            raise ConfigError("rng", f"the snapshot was taken with rng={rng!r}, this env has "
                                     f"rng={self.rng_name!r}")
        self._state = None if state is None else EnvState(**state).to(self.device)
        self._info = None if info is None else {k: v.to(self.device) for k, v in info.items()}
        self.rng.set_state(snapshot["rng"])

    @property
    def bs_xy(self) -> tuple[float, float]:
        """BS horizontal position (m), the area centre."""
        return self._bs_xy

    def __repr__(self) -> str:
        c = self.cfg
        return (f"TwoHopAoIEnv(M={c.num_uavs}, K={c.num_devices}, F={c.hop1_subcarriers}, "
                f"L={c.hop2_subcarriers}, noma_users={c.noma_users}, uav_compute={c.uav_compute}, "
                f"batch_size={tuple(self.batch_size)}, device={self.device})")
