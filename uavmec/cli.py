"""Shared command-line plumbing: config errors become one paragraph and exit code 2."""

from __future__ import annotations

import functools
import json
import sys
from pathlib import Path
from typing import Any, Callable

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
    one names the closest existing key (:func:`uavmec.config_check.unknown_key_message`).
    """
    from uavmec.config_check import unknown_key_message

    message = unknown_key_message(config_name, sys.argv[1:])
    if message is not None:
        print(f"error: {message}", file=sys.stderr)
        sys.exit(2)
    return main()
