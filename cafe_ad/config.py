"""Typed parameters: ``params.yaml`` read into frozen dataclasses.

Every default lives in ``params.yaml`` (documented there); the dataclasses here and in each
package's ``config`` module declare only names and types, never values, so the two cannot drift.
Loading is strict: an unknown key, a missing key or a value of the wrong type is an error that
names the file and the dotted key.

Profiles (``profiles/<name>.yaml``) are partial overrides merged over ``params.yaml``:
``cafe-ad params --profile tiny`` rewrites ``params.yaml`` in place, comments kept.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from pathlib import Path
from typing import Any, Mapping, TypeVar

import yaml

from cafe_ad.params_trace import plain, traced

T = TypeVar("T")

DEFAULT_PARAMS = Path("params.yaml")
PROFILES_DIR = Path("profiles")


class ParamsError(ValueError):
    """A params file is malformed: names the file and the dotted key."""


def _type_ok(value: Any, tp: Any) -> bool:
    origin = typing.get_origin(tp)
    if tp is Any:
        return True
    if origin in (typing.Union, types.UnionType):
        return any(_type_ok(value, a) for a in typing.get_args(tp))
    if tp is type(None):
        return value is None
    if origin in (tuple, list):
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            return False
        if args and args[-1] is Ellipsis:
            return all(_type_ok(v, args[0]) for v in value)
        if args:
            return len(args) == len(value) and all(_type_ok(v, a) for v, a in zip(value, args))
        return True
    if origin is dict:
        kt, vt = typing.get_args(tp) or (Any, Any)
        return isinstance(value, dict) and all(_type_ok(k, kt) and _type_ok(v, vt) for k, v in value.items())
    if tp is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if tp is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if isinstance(tp, type):
        return isinstance(value, tp)
    return True


def _convert(value: Any, tp: Any) -> Any:
    """Normalise YAML values: lists become tuples (frozen), ints become floats where declared."""
    value = plain(value)
    origin = typing.get_origin(tp)
    if tp is float and isinstance(value, int):
        return float(value)
    if origin in (typing.Union, types.UnionType):
        for a in typing.get_args(tp):
            if _type_ok(value, a):
                return _convert(value, a)
    if origin in (tuple, list) and isinstance(value, (list, tuple)):
        args = typing.get_args(tp)
        if args and args[-1] is Ellipsis:
            return tuple(_convert(v, args[0]) for v in value)
        if args:
            return tuple(_convert(v, a) for v, a in zip(value, args))
        return tuple(value)
    return value


def _optional_dataclass(tp: Any) -> Any:
    """``D`` for a field typed ``D | None`` with ``D`` a dataclass (its value given), else ``tp``."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and dataclasses.is_dataclass(args[0]):
            return args[0]
    return tp


def from_mapping(cls: type[T], data: Any, *, source: str = "<params>", prefix: str = "") -> T:
    """Build the frozen dataclass ``cls`` from a mapping, strictly.

    Nested dataclass fields are built recursively. Raises ParamsError naming ``source`` and the
    dotted key for unknown keys, missing keys and type mismatches.
    """
    where = prefix.rstrip(".") or "<top level>"
    if not isinstance(data, Mapping):
        raise ParamsError(f"{source}: '{where}' must be a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ParamsError(f"{source}: unknown key(s) {', '.join(prefix + k for k in unknown)}")
    missing = sorted(set(fields) - set(data))
    if missing:
        raise ParamsError(f"{source}: missing key(s) {', '.join(prefix + k for k in missing)}")
    kwargs = {}
    for name in fields:
        tp, value = hints[name], data[name]
        tp = _optional_dataclass(tp) if value is not None else tp
        if dataclasses.is_dataclass(tp):
            kwargs[name] = from_mapping(tp, value, source=source, prefix=f"{prefix}{name}.")
            continue
        if not _type_ok(value, tp):
            raise ParamsError(f"{source}: '{prefix}{name}' should be {getattr(tp, '__name__', tp)}, got {value!r}")
        kwargs[name] = _convert(value, tp)
    obj = cls(**kwargs)
    check = getattr(obj, "validate", None)
    if check is not None:
        try:
            check()
        except ValueError as err:
            raise ParamsError(f"{source}: '{where}': {err}") from None
    return obj


# libyaml's safe loader when PyYAML was built with it: the same documents, ~8x faster on params.yaml
# (which every stage and every simulation worker reads several times)
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def read_yaml(path: Path) -> dict:
    path = Path(path)
    if not path.exists():
        raise ParamsError(f"{path}: params file not found")
    try:
        data = yaml.load(path.read_text(), Loader=_SAFE_LOADER)
    except yaml.YAMLError as err:
        raise ParamsError(f"{path}: not valid YAML: {err}") from None
    if not isinstance(data, dict):
        raise ParamsError(f"{path}: the top level must be a mapping")
    return traced(data)


# Mappings keyed by a name the params file need not list (a planner's runs): a profile may add keys
# there; which names are planners is the simulation layer's knowledge, so `cafe-ad params`
# (cafe_ad/stages/params.py: check_profile_planners) checks them, and EvaluateConfig the values.
OPEN_MAPPINGS = ("evaluate.planner_splits.", "evaluate.planner_observations.")


def deep_merge(base: Mapping, override: Mapping, *, source: str = "<profile>", prefix: str = "") -> dict:
    """Merge ``override`` into ``base``; a key unknown to ``base`` is an error (typos never pass),
    except inside the OPEN_MAPPINGS."""
    out = dict(base)
    for key, value in override.items():
        if key not in base and prefix not in OPEN_MAPPINGS:
            raise ParamsError(f"{source}: unknown key {prefix}{key}")
        if isinstance(value, Mapping) and isinstance(base[key], Mapping):
            out[key] = deep_merge(base[key], value, source=source, prefix=f"{prefix}{key}.")
        else:
            out[key] = value
    return out


def load_section(cls: type[T], section: str, path: Path = DEFAULT_PARAMS) -> T:
    """Read one top-level section of a params file into ``cls``."""
    data = read_yaml(path)
    if section not in data:
        raise ParamsError(f"{path}: missing section '{section}'")
    return from_mapping(cls, data[section], source=str(path), prefix=f"{section}.")


def load_value(path: Path, dotted: str, tp: Any) -> Any:
    """One value of a params file by its dotted key, checked against ``tp`` (what the ground floor
    reads of a section whose typed class lives higher up, e.g. ``cache.out_dir``; the owning stage
    still loads and validates the whole section)."""
    return value_at(read_yaml(path), dotted, tp, path)


def value_at(raw: Mapping, dotted: str, tp: Any, path: Path) -> Any:
    """``load_value`` on a params file already read (``raw``; ``path`` names it in errors), for a
    caller that reads several values of one file."""
    node: Any = raw
    for i, key in enumerate(dotted.split(".")):
        if not isinstance(node, Mapping) or key not in node:
            raise ParamsError(f"{path}: missing key '{'.'.join(dotted.split('.')[: i + 1])}'")
        node = node[key]
    if not _type_ok(node, tp):
        raise ParamsError(f"{path}: '{dotted}' must be {getattr(tp, '__name__', tp)}, got {type(node).__name__}")
    return plain(node)


def apply_profile(params_path: Path, profile: str, profiles_dir: Path = PROFILES_DIR) -> None:
    """Rewrite ``params_path`` with ``profiles/<profile>.yaml`` merged in, keeping its comments."""
    from ruamel.yaml import YAML  # round-trip loader: keeps the documentation comments

    prof_path = Path(profiles_dir) / f"{profile}.yaml"
    if not prof_path.exists():
        known = sorted(p.stem for p in Path(profiles_dir).glob("*.yaml"))
        raise ParamsError(f"{prof_path}: no such profile (known: {', '.join(known) or 'none'})")
    override = read_yaml(prof_path)
    deep_merge(read_yaml(params_path), override, source=str(prof_path))  # validates keys
    rt = YAML()
    rt.preserve_quotes = True
    doc = rt.load(Path(params_path).read_text())

    def _assign(node, values):
        for key, value in values.items():
            if isinstance(value, Mapping) and isinstance(node.get(key), Mapping):
                _assign(node[key], value)
            else:
                node[key] = value

    _assign(doc, override)
    tmp = Path(str(params_path) + ".tmp")
    with tmp.open("w") as fh:
        rt.dump(doc, fh)
    tmp.replace(params_path)
