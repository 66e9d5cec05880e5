"""The effective deployment config, layered: defaults < base < file < environment < command line.

- *base*: plain data to start from (``chasecam fly --scenario`` takes a scenario's
  companion-side sections, as a rehearsal would);
- *file*: a YAML file (``--config``), strict like the scenario files;
- *environment*: ``CHASECAM_<SECTION>__<KEY>=value`` (``__`` between levels, e.g.
  ``CHASECAM_CONNECTION__URL=tcp:127.0.0.1:5760``, ``CHASECAM_CHASE__ALTITUDE_M=15``),
  the value parsed as YAML;
- *command line*: ``KEY.PATH=value`` pairs (``--set chase.altitude_m=15``) and the named
  flags (``--connect``, ``--camera``) that are shorthands for them.

:func:`effective` returns the loaded :class:`DeploymentConfig` and, for every key, where
its value came from; :func:`explain` renders both as the table ``chasecam config --print``
shows.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from chasecam.companion.config import DeploymentConfig
from chasecam.schema import ConfigError, describe, load

ENV_PREFIX = "CHASECAM_"


def _set_path(tree: dict[str, Any], path: str, value: Any, where: str) -> None:
    keys = path.split(".")
    node = tree
    for k in keys[:-1]:
        nxt = node.setdefault(k, {})
        if not isinstance(nxt, dict):
            raise ConfigError(f"{where}: {path}: {k} is not a section")
        node = nxt
    node[keys[-1]] = value


def _leaves(tree: Mapping[str, Any], prefix: str = "") -> list[str]:
    out: list[str] = []
    for k, v in tree.items():
        p = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            out.extend(_leaves(v, p + "."))
        else:
            out.append(p)
    return out


def _merge(dst: dict[str, Any], src: Mapping[str, Any]) -> None:
    for k, v in src.items():
        if isinstance(v, dict) and isinstance(dst.get(k), dict):
            _merge(dst[k], v)
        else:
            dst[k] = v


def _parse_value(text: str, where: str) -> Any:
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{where}: value {text!r} is not valid YAML: {exc}") from exc


def read_file(path: str | Path) -> dict[str, Any]:
    """A deployment YAML file as plain data; ConfigError naming the file if it is bad."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file {p} does not exist")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML: {exc}") from exc
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: expected a mapping of sections, got {type(data).__name__}")
    return data


def from_environment(env: Mapping[str, str]) -> dict[str, Any]:
    """``CHASECAM_SECTION__KEY`` variables as a nested mapping (others are ignored)."""
    out: dict[str, Any] = {}
    for name, text in sorted(env.items()):
        if not name.startswith(ENV_PREFIX) or "__" not in name:
            continue
        path = ".".join(part.lower() for part in name[len(ENV_PREFIX) :].split("__"))
        _set_path(out, path, _parse_value(text, name), name)
    return out


def from_pairs(pairs: list[str]) -> dict[str, Any]:
    """``KEY.PATH=value`` pairs as a nested mapping."""
    out: dict[str, Any] = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {pair!r}: expected KEY.PATH=VALUE, e.g. chase.altitude_m=15")
        _set_path(out, key.strip(), _parse_value(text, f"--set {key}"), f"--set {key}")
    return out


def effective(
    base: Mapping[str, Any] | None = None,
    file: str | Path | None = None,
    env: Mapping[str, str] | None = None,
    cli: Mapping[str, Any] | None = None,
    base_name: str = "base",
) -> tuple[DeploymentConfig, dict[str, str]]:
    """The loaded config and ``{key path: source}`` for the keys set by a layer."""
    tree: dict[str, Any] = {}
    sources: dict[str, str] = {}
    layers: list[tuple[str, Mapping[str, Any]]] = []
    if base:
        layers.append((base_name, base))
    if file is not None:
        layers.append((f"file {file}", read_file(file)))
    if env:
        layers.append(("environment", from_environment(env)))
    if cli:
        layers.append(("command line", cli))
    for name, data in layers:
        _merge(tree, dict(data))
        for leaf in _leaves(data):
            sources[leaf] = name
    return load(DeploymentConfig, tree), sources


def as_data(obj: Any) -> dict[str, Any]:
    """A config dataclass as plain data (tuples as lists), for use as a base layer."""
    data = dataclasses.asdict(obj)

    def plain(x: Any) -> Any:
        if isinstance(x, dict):
            return {k: plain(v) for k, v in x.items()}
        if isinstance(x, list | tuple):
            return [plain(v) for v in x]
        return x

    return plain(data)


def value_at(cfg: Any, path: str) -> Any:
    """The value of ``path`` (``chase.altitude_m``) in a config object."""
    for k in path.split("."):
        cfg = getattr(cfg, k)
    return cfg


def explain(cfg: DeploymentConfig, sources: Mapping[str, str]) -> str:
    """Every key, its effective value, unit, where it came from, and its doc line."""
    lines = []
    for key, unit, rng, doc in describe(DeploymentConfig):
        val = value_at(cfg, key)
        src = next(
            (s for k, s in sources.items() if k == key or key.startswith(k + ".")), "default"
        )
        u = f" {unit}" if unit else ""
        lines.append(f"{key} = {val!r}{u}    [{src}]  {rng}  # {doc}".rstrip())
    return "\n".join(lines)
