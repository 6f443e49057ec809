"""Typed configs: every field of a dataclass config checked against its annotation, whether
it came from YAML or from Python.

``pydrake.common.yaml.yaml_load_typed`` reads a YAML file into a dataclass, but a value of the
wrong kind ends in an untyped error that does not name the field (``disturbance: 5`` raised
``AssertionError: 5``; ``initial_gripper_pose: 3`` "'int' object is not iterable").
:func:`check_fields` walks the annotations first and raises GraspInputError naming the field,
what it must be and what it got; :func:`load_yaml` reads a file with it (through
``yaml_load_typed``), :func:`from_mapping` builds a dataclass from a checked mapping with its
constructor (so that the dataclass' own checks run: the nested pipeline config).

Annotations understood: ``float`` (an int or float, not a bool, or a string of a number as
Drake's reader takes ``1e9``), ``int``, ``bool``, ``str``,
``list[T]`` and ``tuple[T, ...]`` (a list, tuple or array of T), ``T | None`` and nested
dataclasses (a mapping of
their fields, or an instance).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from pathlib import Path

import numpy as np

from drake_grasp.errors import GraspInputError

#: Largest YAML config read [bytes].
MAX_CONFIG_BYTES = 2**20


def _describe(kind) -> str:
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    if origin in (typing.Union, types.UnionType):
        return " or ".join("None" if a is type(None) else _describe(a) for a in args)
    if origin in (list, tuple):
        return f"a list of {_plural(args[0])}" if args else "a list"
    if dataclasses.is_dataclass(kind):
        return f"a mapping of {kind.__name__} fields"
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(
        kind, getattr(kind, "__name__", str(kind))
    )


def _plural(kind) -> str:
    if typing.get_origin(kind) is list:
        return "lists of " + _plural(typing.get_args(kind)[0])
    return {float: "numbers", int: "integers", bool: "booleans", str: "strings"}.get(
        kind, _describe(kind)
    )


def _is_number(value) -> bool:
    """An int or float (not a bool), or a string of one: Drake's YAML reader takes
    ``1e9``, which YAML 1.1 (PyYAML) reads as a string."""
    if isinstance(value, str):
        try:
            float(value)
        except ValueError:
            return False
        return True
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_
    )


def _problem(value, kind, where: str, raw: bool) -> str | None:
    """Why ``value`` is not of type ``kind`` (None: it is)."""
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        reasons = [_problem(value, a, where, raw) for a in args if a is not type(None)]
        if any(r is None for r in reasons):
            return None
        if len(reasons) == 1:
            return reasons[0]
        return f"{where} must be {_describe(kind)}, got {value!r}"
    if origin in (list, tuple):
        if not isinstance(value, list | tuple | np.ndarray) or isinstance(value, str):
            return f"{where} must be {_describe(kind)}, got {value!r}"
        for index, item in enumerate(value):
            reason = _problem(item, args[0], f"{where}[{index}]", raw) if args else None
            if reason:
                return reason
        return None
    if dataclasses.is_dataclass(kind):
        return _dataclass_problem(value, kind, where, raw)
    ok = {
        float: _is_number,
        int: lambda v: isinstance(v, int | np.integer) and not isinstance(v, bool | np.bool_),
        bool: lambda v: isinstance(v, bool | np.bool_),
        str: lambda v: isinstance(v, str),
    }.get(kind)
    if ok is None or ok(value):
        return None
    return f"{where} must be {_describe(kind)}, got {value!r}"


def _dataclass_problem(value, schema, where: str, raw: bool) -> str | None:
    """As :func:`_problem` for a dataclass: an instance, or (``raw``: data read from a file)
    a mapping of its fields."""
    hints = typing.get_type_hints(schema)
    fields = {f.name for f in dataclasses.fields(schema)}
    if isinstance(value, schema):
        items = {name: getattr(value, name) for name in fields}
    elif raw and isinstance(value, dict):
        unknown = sorted(str(k) for k in value if k not in fields)
        if unknown:
            return f"{where or schema.__name__} has unknown fields {unknown}"
        items = value
    else:
        wanted = _describe(schema) if raw else f"a {schema.__name__}"
        return f"{where or schema.__name__} must be {wanted}, got {value!r}"
    for name, item in items.items():
        reason = _problem(item, hints[name], f"{where}.{name}" if where else name, raw)
        if reason:
            return reason
    return None


def check_fields(value, schema, source: str = "") -> None:
    """GraspInputError (prefixed with ``source``) unless ``value`` (an instance of the
    dataclass ``schema`` or a mapping of its fields) has every field of its annotated type.
    A mapping is data read from a file: nested dataclass fields may be mappings too; in an
    instance they must be instances."""
    reason = _dataclass_problem(value, schema, "", isinstance(value, dict))
    if reason:
        raise GraspInputError(f"{source}: {reason}" if source else reason)


def _build(value, kind):
    """``value`` (checked by :func:`check_fields`) as the annotation ``kind`` asks: nested
    dataclasses built from their mappings, tuples from lists, numbers in strings as floats."""
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    if value is None:
        return None
    if origin in (typing.Union, types.UnionType):
        options = [a for a in args if a is not type(None)]
        fits = [a for a in options if _problem(value, a, "", True) is None]
        return _build(value, fits[0]) if fits else value
    if dataclasses.is_dataclass(kind) and isinstance(value, dict):
        return from_mapping(kind, value)
    if origin is tuple and isinstance(value, list | tuple):
        return tuple(_build(v, args[0]) if args else v for v in value)
    if origin is list and isinstance(value, list | tuple):
        return [_build(v, args[0]) if args else v for v in value]
    if kind is float and isinstance(value, str):
        return float(value)
    return value


def from_mapping(schema, data: dict, source: str = ""):
    """The ``schema`` dataclass built from a mapping of its fields (nested dataclass fields may
    be mappings; fields not given keep their defaults), every field type-checked first:
    GraspInputError (prefixed with ``source``) naming an unknown or ill-typed field. The
    dataclass is constructed with its fields as keyword arguments, so its own checks
    (``__post_init__``) run on the values given."""
    if not isinstance(data, dict):
        where = f"{source}: " if source else ""
        raise GraspInputError(f"{where}must be a mapping of {schema.__name__} fields, got {data!r}")
    check_fields(data, schema, source)
    hints = typing.get_type_hints(schema)
    return schema(**{name: _build(value, hints[name]) for name, value in data.items()})


def read_yaml_mapping(path, schema) -> dict:
    """The mapping in the YAML file ``path`` (at most :data:`MAX_CONFIG_BYTES`, UTF-8, safe
    loading), every field checked against the dataclass ``schema``; GraspInputError naming
    the file and the field."""
    data, _, where = _read_yaml(path, schema)
    check_fields(data, schema, where)
    return data


def load_yaml(path, schema, retain_map_defaults: bool = True):
    """The ``schema`` dataclass read from the YAML file ``path`` (fields not given keep their
    defaults), every field type-checked first; GraspInputError naming the file and field.
    ``retain_map_defaults`` is pydrake's: True merges a mapping field given in the file into
    its default, False replaces the default."""
    from pydrake.common.yaml import yaml_load_typed

    data, text, where = _read_yaml(path, schema)
    check_fields(data, schema, where)
    try:
        return yaml_load_typed(schema=schema, data=text, retain_map_defaults=retain_map_defaults)
    except (RuntimeError, TypeError, ValueError, AssertionError) as exc:
        raise GraspInputError(f"{where}: {' '.join(str(exc).split())}") from None


def read_yaml_data(path, schema) -> dict:
    """The mapping in the YAML file ``path`` unchecked (size, encoding and YAML errors as
    GraspInputError naming the file; ``schema`` names what it must hold): to read one key
    that decides the schema of the rest (a hand description's ``family``)."""
    return _read_yaml(path, schema)[0]


def _read_yaml(path, schema) -> tuple[dict, str, str]:
    """The mapping, the text and the error prefix of the YAML file ``path``."""
    import yaml

    file = Path(path)
    where = f"cannot read {str(path)!r}"
    try:
        if file.stat().st_size > MAX_CONFIG_BYTES:
            raise GraspInputError(f"{where}: a config of more than {MAX_CONFIG_BYTES:,} bytes")
        text = file.read_text(encoding="utf-8")
        data = yaml.safe_load(text)
    except OSError as exc:
        raise GraspInputError(f"{where}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise GraspInputError(f"{where}: not a UTF-8 text file ({exc.reason})") from None
    except yaml.YAMLError as exc:
        raise GraspInputError(f"{where}: not valid YAML: {' '.join(str(exc).split())}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise GraspInputError(f"{where}: must be a mapping of {schema.__name__} fields")
    return data, text, where


__all__ = ["check_fields", "from_mapping", "load_yaml", "read_yaml_data", "read_yaml_mapping"]
