"""Shared command-line plumbing and the checks of command-line values.

Config and usage errors become one paragraph and exit code 2 (:func:`refuse_bad_input`,
:func:`run_app`). The checks catch values that would otherwise fail late or with a
traceback; each raises :class:`~uavmec.errors.UsageError` naming the key: strict integers
and booleans (``seed=abc``, ``eval.episodes=2.5``, ``resume=maybe``), the torch device
(``device=cuda`` on a CPU-only build), the logger backend's package (``logger=tensorboard``
without tensorboard), and override keys that do not exist (``env.num_device=9`` → "did you
mean `env.num_devices`?", checked before Hydra composes, see :func:`unknown_key_message`).
"""

from __future__ import annotations

import difflib
import functools
import importlib.util
import json
import sys
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from omegaconf import DictConfig, OmegaConf

from uavmec.errors import UsageError
from uavmec.training import config as _schemas  # noqa: F401 (registers the config schemas)
from uavmec.env.config import ConfigError, EnvConfig


CONF_DIR = str(Path(__file__).resolve().parents[1] / "conf")
"""The Hydra config directory, absolute: the apps also run in-process (tests, notebooks)."""


def env_config_from(cfg: DictConfig) -> EnvConfig:
    """The validated :class:`EnvConfig` of a Hydra ``env`` node."""
    node = OmegaConf.to_container(cfg.env, resolve=True)
    try:
        return EnvConfig.from_dict(node)
    except ConfigError as err:
        raise ConfigError(f"env.{err.key}", str(err).split(": ", 1)[1]) from None


def refuse_bad_input(main: Callable[[DictConfig], Any]) -> Callable[[DictConfig], Any]:
    """Wrap a Hydra task so config/usage errors print one paragraph and exit 2, no traceback."""

    @functools.wraps(main)
    def wrapper(cfg: DictConfig) -> Any:
        try:
            return main(cfg)
        except (ConfigError, UsageError) as err:
            print(f"error: {err}", file=sys.stderr)
            sys.exit(2)

    return wrapper


def print_last_line(summary: dict[str, Any]) -> None:
    """The machine-readable last line of a command: one JSON object."""
    print(json.dumps(summary, sort_keys=True), flush=True)


def run_app(main: Callable[[], Any], config_name: str) -> Any:
    """Run a Hydra main after refusing, in one line, an override of a key that does not exist.

    Hydra's own message for ``env.num_device=9`` advises ``+env.num_device=9``; this
    one names the closest existing key (:func:`unknown_key_message`).
    """
    message = unknown_key_message(config_name, sys.argv[1:])
    if message is not None:
        print(f"error: {message}", file=sys.stderr)
        sys.exit(2)
    return main()


def check_int(key: str, value: Any, *, minimum: int | None = None,
              allow_none: bool = False) -> int | None:
    """``value`` if it is an integer (not a bool, not 2.5, not "abc") ≥ ``minimum``."""
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, int):
        raise UsageError(f"`{key}` must be an integer{'' if minimum is None else f' ≥ {minimum}'}"
                         f", got {value!r}")
    if minimum is not None and value < minimum:
        raise UsageError(f"`{key}` must be an integer ≥ {minimum}, got {value!r}")
    return int(value)


def check_bool(key: str, value: Any) -> bool:
    """``value`` if it is ``true`` or ``false`` (``resume=maybe`` is not)."""
    if not isinstance(value, bool):
        raise UsageError(f"`{key}` must be true or false, got {value!r}")
    return value


def check_device(device: Any) -> str:
    """A torch device this build and machine can use: ``cpu``, ``cuda[:i]`` or ``mps``."""
    import torch

    text = str(device)
    try:
        dev = torch.device(text)
    except (RuntimeError, ValueError):
        raise UsageError(f"`device` must be a torch device such as cpu, cuda or cuda:1; "
                         f"got `{text}`") from None
    if dev.type == "cpu":
        return text
    if dev.type == "cuda":
        if torch.version.cuda is None:
            raise UsageError(f"`device={text}`: this torch build ({torch.__version__}) has no "
                             "CUDA; install a CUDA build of torch (docs/gpu.md) or use device=cpu")
        if not torch.cuda.is_available():
            raise UsageError(f"`device={text}`: torch {torch.__version__} has CUDA but sees no GPU "
                             "(check nvidia-smi and CUDA_VISIBLE_DEVICES)")
        if dev.index is not None and dev.index >= torch.cuda.device_count():
            raise UsageError(f"`device={text}`: only {torch.cuda.device_count()} CUDA device(s) "
                             f"visible (cuda:0 … cuda:{torch.cuda.device_count() - 1})")
        return text
    if dev.type == "mps":
        if not torch.backends.mps.is_available():
            raise UsageError(f"`device={text}`: MPS is not available with this torch build or "
                             "machine; use device=cpu")
        return text
    raise UsageError(f"`device` must be cpu, cuda[:i] or mps; got `{text}`")


_LOGGER_PACKAGES = {"tensorboard": ("tensorboard", "pip install -e '.[tensorboard]'"),
                    "wandb": ("wandb", "pip install wandb")}


def check_logger(logger_cfg: Mapping[str, Any]) -> None:
    """The logger backend is known and its package is installed (checked before any work)."""
    backend = str(logger_cfg.get("backend", "csv"))
    if backend not in ("csv", "wandb", "tensorboard", "none", ""):
        raise UsageError(f"`logger.backend` must be one of csv, wandb, tensorboard, none; "
                         f"got `{backend}`")
    if backend == "wandb":
        mode = str(logger_cfg.get("mode", "offline"))
        if mode not in ("offline", "online", "disabled"):
            raise UsageError(f"`logger.mode` must be offline, online or disabled; got `{mode}`")
    if backend in _LOGGER_PACKAGES:
        package, how = _LOGGER_PACKAGES[backend]
        if importlib.util.find_spec(package) is None:
            raise UsageError(f"`logger={backend}` needs the `{package}` package, which is not "
                             f"installed: {how}, or use logger=csv")


def _missing(cfg: Any, key: str) -> tuple[str, list[str]] | None:
    """``(deepest existing parent, its keys)`` if ``key`` is not in ``cfg``, else None."""
    from omegaconf import DictConfig

    node, parts = cfg, key.split(".")
    for i, part in enumerate(parts):
        try:
            if not isinstance(node, DictConfig) or node._is_none():
                return None  # a list, a leaf or a null node: Hydra reports it
            if part not in node:
                return ".".join(parts[:i]), [str(k) for k in node.keys()]
            node = node._get_node(part)
        except Exception:
            return None
    return None


def unknown_key_message(config_name: str, args: Sequence[str],
                        config_dir: str | Path = CONF_DIR) -> str | None:
    """One line for the first override of a key the composed config lacks, else None.

    Hydra would refuse it too, but advises a ``+`` (which adds a key the program then
    refuses); this names the key and the closest existing one. Overrides with
    ``+``/``++``/``~``, ``hydra.*`` keys and anything Hydra cannot parse or compose are
    left to Hydra, as is everything when a config group is swept (``-m algo=frl,maddpg``).
    """
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.core.override_parser.types import OverrideType

    lines = [a for a in args if not a.startswith("-")]
    if not lines:
        return None
    try:
        parsed = OverridesParser.create().parse_overrides(lines)
    except Exception:
        return None
    if GlobalHydra.instance().is_initialized():
        return None
    try:
        with initialize_config_dir(config_dir=str(Path(config_dir).resolve()), version_base="1.3"):
            groups = set(compose(config_name, return_hydra_config=True).hydra.runtime.choices)
            group_ovs = [o for o in parsed if o.key_or_group in groups or o.package is not None]
            if any(o.is_sweep_override() for o in group_ovs):
                return None
            cfg = compose(config_name, overrides=[o.input_line for o in group_ovs])
    except Exception:
        return None  # an unknown group option and the like: Hydra's own message lists them
    for o in parsed:
        key = o.key_or_group
        if (o in group_ovs or o.type != OverrideType.CHANGE or key.startswith("hydra.")
                or key == "hydra"):
            continue
        found = _missing(cfg, key)
        if found is None:
            continue
        parent, keys = found
        last = key.split(".")[len(parent.split(".")) if parent else 0]
        match = difflib.get_close_matches(last, keys, n=1, cutoff=0.6)
        where = f"`{parent}`" if parent else "the config"
        if match:
            near = f"{parent}.{match[0]}" if parent else match[0]
            return f"`{key}` is not a key of {where}; did you mean `{near}`?"
        return f"`{key}` is not a key of {where}; valid keys: {', '.join(sorted(keys))}"
    return None
