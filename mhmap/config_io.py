"""The configuration tree as a TOML file, and the command-line overrides on top of it.

* :func:`dump_toml` writes the whole tree (every section a table, every knob a key);
  :func:`load_toml` reads a file back (partial files keep the defaults of what they leave out).
  TOML has no null: an unset optional knob is written as the string ``"none"``.
* The commands take ``--config FILE`` and ``--set SECTION.KEY=VALUE`` (repeatable, the value in
  TOML syntax: ``--set filter.n_particles=80``, ``--set gait.recovery.curl_biases=[0.2,0.4]``),
  applied in that order, then the older shorthands ``--particles`` / ``--n-jobs``.
"""
from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any

from .config import ConfigError, MhmapConfig, from_dict, to_dict
from .errors import UserError

NONE = "none"


def _toml_value(v: Any, where: str) -> str:
    if v is None:
        return f'"{NONE}"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)                        # TOML spells inf, -inf and nan as Python does
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x, where) for x in v) + "]"
    raise ConfigError(f"{where}: cannot write a {type(v).__name__} to TOML")


def dump_toml(cfg: MhmapConfig) -> str:
    """The whole configuration tree as TOML text (round trip: ``load_toml`` gives ``cfg``)."""
    out: list[str] = []

    def table(d: dict, path: str) -> None:
        leaves = {k: v for k, v in d.items() if not isinstance(v, dict)}
        if path:
            out.append(f"\n[{path}]")
        for k, v in leaves.items():
            out.append(f"{k} = {_toml_value(v, f'{path}.{k}')}")
        for k, v in d.items():
            if isinstance(v, dict):
                table(v, f"{path}.{k}" if path else k)

    table(to_dict(cfg), "")
    return "# mhmap configuration (mhmap.config.MhmapConfig); \"none\" = unset\n" + "\n".join(out).lstrip("\n") + "\n"


def _nones(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _nones(v) for k, v in d.items()}
    if isinstance(d, list):
        return [_nones(v) for v in d]
    return None if d == NONE else d


def load_toml(path) -> MhmapConfig:
    """The configuration in TOML file ``path`` (missing keys keep their defaults)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise UserError(f"{path}: no such configuration file") from None
    except tomllib.TOMLDecodeError as exc:
        raise UserError(f"{path}: not valid TOML ({exc})") from None
    try:
        return from_dict(MhmapConfig, _nones(data))
    except ConfigError as exc:
        raise UserError(f"{path}: {exc}") from None


def apply_set(cfg: MhmapConfig, item: str) -> MhmapConfig:
    """``cfg`` with one ``SECTION.KEY=VALUE`` override (VALUE in TOML syntax)."""
    key, sep, text = item.partition("=")
    key = key.strip()
    if not sep or not key:
        raise UserError(f"--set {item!r}: expected SECTION.KEY=VALUE")
    try:
        value = _nones(tomllib.loads(f"v = {text.strip()}")["v"])
    except tomllib.TOMLDecodeError:
        value = _nones(text.strip())         # a bare word is a string (--set sensing.raster=opencv) or none
    nested: dict = {}
    d = nested
    parts = key.split(".")
    for p in parts[:-1]:
        d = d.setdefault(p, {})
    d[parts[-1]] = value
    merged = _merge(to_dict(cfg), nested)
    try:
        return from_dict(MhmapConfig, merged)
    except ConfigError as exc:
        raise UserError(f"--set {item}: {exc}") from None


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(base[k], v) if isinstance(v, dict) and isinstance(base.get(k), dict) else v
    return out


def add_config_arguments(p) -> None:
    """``--config`` and ``--set`` on an argparse (sub)parser."""
    p.add_argument("--config", metavar="FILE", default=None,
                   help="TOML configuration file (see `mhmap config`); missing keys keep their defaults")
    p.add_argument("--set", metavar="SECTION.KEY=VALUE", action="append", default=[],
                   help="override one configuration key (TOML value), e.g. filter.n_particles=80; repeatable")


def apply_sets(cfg: MhmapConfig, items) -> MhmapConfig:
    """``cfg`` with each ``SECTION.KEY=VALUE`` of ``items`` applied in order (:func:`apply_set`)."""
    for item in items or []:
        cfg = apply_set(cfg, item)
    return cfg


def config_from_args(args) -> MhmapConfig:
    """The configuration a command runs with: defaults ← ``--config`` ← ``--set`` ← ``--particles``/``--n-jobs``."""
    path = getattr(args, "config", None)
    cfg = apply_sets(load_toml(path) if path else MhmapConfig(), getattr(args, "set", None))
    return apply_overrides(cfg, getattr(args, "particles", None), getattr(args, "n_jobs", None))


def apply_overrides(cfg: MhmapConfig, particles=None, n_jobs=None) -> MhmapConfig:
    """``--particles`` / ``--n-jobs``: shorthands for ``filter.n_particles`` / ``filter.n_jobs``."""
    f = cfg.filter
    if particles is not None:
        if particles < 1:
            raise UserError(f"--particles must be at least 1, got {particles}")
        f = dataclasses.replace(f, n_particles=int(particles))
    if n_jobs is not None:
        if n_jobs < 1:
            raise UserError(f"--n-jobs must be at least 1, got {n_jobs}")
        f = dataclasses.replace(f, n_jobs=int(n_jobs))
    return dataclasses.replace(cfg, filter=f)
