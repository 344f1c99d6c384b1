"""Small checked records (in the manner of sympy.physics.mechanics' loads): dataclasses whose
fields state their kind, checked on construction, with ``to_dict``/``from_dict``.

A field is declared with :func:`req` (must be given) or :func:`opt` (may be None; left out of
``to_dict`` when None unless ``keep_none``). Kinds: ``"str"``, ``"int"``, ``"float"`` (an int
is taken; NaN and infinities are refused unless ``finite=False``), ``"bool"``, ``"list"``,
``"list[str]"``, ``"list[float]"``, ``"mapping"``, ``"array"`` (a float numpy array; a list
in ``to_dict``), ``"mapping[array]"``, ``"any"``, or a :class:`Checked` subclass
(a nested record, given as one or as its dict). ``from_dict`` refuses keys the record does
not have, so a misspelt or foreign field is named rather than ignored; a versioned record
(``FORMAT`` set) also refuses a dict of another format.
"""
from __future__ import annotations

import math
from dataclasses import MISSING, field, fields
from typing import ClassVar

import numpy as np

from .bagio import RecordError


def req(kind, finite=True):
    """A required field of ``kind``."""
    return field(metadata={"kind": kind, "finite": finite, "required": True})


def opt(kind, default=None, keep_none=False, finite=True, factory=None):
    """An optional field of ``kind`` (None allowed)."""
    meta = {"kind": kind, "finite": finite, "required": False, "keep_none": keep_none}
    if factory is not None:
        return field(default_factory=factory, metadata=meta)
    return field(default=default, metadata=meta)


def _fail(cls, name, message, source):
    raise RecordError(f"{cls.__name__}.{name}: {message}", source=source)


def _coerce(cls, name, kind, value, finite, source):
    """``value`` as ``kind`` (a copy for containers), or RecordError naming the field."""
    if isinstance(kind, type) and issubclass(kind, Checked):
        if isinstance(value, kind):
            return value
        if isinstance(value, dict):
            return kind.from_dict(value, source=source)
        _fail(cls, name, f"expected a {kind.__name__} mapping, got {type(value).__name__}",
              source)
    if kind == "any":
        return value
    if kind == "str":
        if isinstance(value, str):
            return value
    elif kind == "bool":
        if isinstance(value, bool) or getattr(getattr(value, "dtype", None), "kind", "") == "b":
            return bool(value)
    elif kind == "int":
        if isinstance(value, int) and not isinstance(value, bool):
            return int(value)
        if hasattr(value, "dtype") and getattr(value.dtype, "kind", "") in "iu":
            return int(value)
    elif kind == "float":
        if isinstance(value, (int, float)) and not isinstance(value, bool) or \
                (hasattr(value, "dtype") and getattr(value.dtype, "kind", "") in "iuf"):
            try:
                v = float(value)
            except OverflowError:
                _fail(cls, name, f"{value!r:.40} is too large for a float", source)
            if finite and not math.isfinite(v):
                _fail(cls, name, f"must be finite, got {v}", source)
            return v
    elif kind == "list":
        if isinstance(value, (list, tuple)):
            return list(value)
    elif kind == "list[str]":
        if isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
            return list(value)
    elif kind == "list[float]":
        if isinstance(value, (list, tuple)):
            return [_coerce(cls, f"{name}[{i}]", "float", v, finite, source)
                    for i, v in enumerate(value)]
    elif kind == "mapping":
        if isinstance(value, dict):
            return dict(value)
    elif kind == "array":
        try:
            arr = np.array(value, dtype=float)
        except (TypeError, ValueError, OverflowError):
            arr = None
        if arr is not None:
            if finite and not np.isfinite(arr).all():
                _fail(cls, name, "holds NaN or infinite values", source)
            return arr
    elif kind == "mapping[array]":
        if isinstance(value, dict):
            return {str(k): _coerce(cls, f"{name}[{k}]", "array", v, finite, source)
                    for k, v in value.items()}
    else:  # pragma: no cover - a declaration error, not a data error
        raise TypeError(f"{cls.__name__}.{name}: unknown field kind {kind!r}")
    _fail(cls, name, f"expected {kind}, got {type(value).__name__} {value!r:.60}", source)


class Checked:
    """Mixin of a checked dataclass (declare fields with :func:`req`/:func:`opt`)."""

    FORMAT: ClassVar[str] = None          # "name/version" of a top-level record

    def __post_init__(self):
        self._check(getattr(self, "_source", None))

    def _check(self, source=None):
        for f in fields(self):
            meta = f.metadata
            if "kind" not in meta:
                continue
            v = getattr(self, f.name)
            if v is None and f.default_factory is not MISSING:
                v = f.default_factory()           # an absent list is the empty list
                object.__setattr__(self, f.name, v)
            if v is None:
                if meta["required"]:
                    _fail(type(self), f.name, "is required", source)
                continue
            object.__setattr__(self, f.name,
                               _coerce(type(self), f.name, meta["kind"], v, meta["finite"],
                                       source))
        self.validate(source)

    def validate(self, source=None):
        """Cross-field checks of a record (override; raise RecordError via :meth:`fail`)."""

    def fail(self, name, message, source=None):
        _fail(type(self), name, message, source)

    def to_dict(self):
        """Plain data (YAML/JSON-safe): nested records as dicts, None fields left out unless
        declared ``keep_none``; a versioned record starts with its ``format``."""
        out = {"format": self.FORMAT} if self.FORMAT else {}
        for f in fields(self):
            meta = f.metadata
            if "kind" not in meta:
                continue
            v = getattr(self, f.name)
            if v is None and not meta.get("keep_none", meta["required"]):
                continue
            out[f.name] = _plain(v)
        return out

    @classmethod
    def from_dict(cls, data, source=None):
        """The record of ``data`` (as from :meth:`to_dict`); RecordError names what is wrong:
        not a mapping, another format, an unknown key, a missing or mistyped field."""
        if not isinstance(data, dict):
            raise RecordError(f"{cls.__name__}: expected a mapping, got "
                              f"{type(data).__name__}", source=source)
        data = dict(data)
        if cls.FORMAT:
            fmt = data.pop("format", None)
            if fmt != cls.FORMAT:
                raise RecordError(f"{cls.__name__}: format {fmt!r} is not {cls.FORMAT!r}",
                                  source=source)
        names = {f.name: f for f in fields(cls) if "kind" in f.metadata}
        unknown = sorted(set(map(str, data)) - set(names))
        if unknown:
            raise RecordError(f"{cls.__name__}: unknown field(s) {', '.join(unknown)}",
                              source=source)
        for n, f in names.items():
            if f.metadata["required"] and n not in data:
                _fail(cls, n, "is missing", source)
        # built without __init__ so that the checks (and nested records, via _coerce) name
        # ``source``; absent fields take their defaults
        obj = cls.__new__(cls)
        for n, f in names.items():
            if n in data:
                val = data[n]
            elif f.default is not MISSING:
                val = f.default
            elif f.default_factory is not MISSING:
                val = f.default_factory()
            else:
                val = None
            object.__setattr__(obj, n, val)
        obj._check(source)
        return obj


class YamlRecord(Checked):
    """A checked record that is also a YAML document (a summary file, a String message):
    ``WHAT`` names it in the refusal of text that is not YAML."""

    WHAT: ClassVar[str] = "record"

    def to_yaml(self):
        import yaml

        return yaml.safe_dump(self.to_dict(), sort_keys=False, width=100)

    @classmethod
    def from_yaml(cls, text, source=None):
        import yaml

        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise RecordError(f"the {cls.WHAT} is not YAML ({exc})", source=source) \
                from None
        return cls.from_dict(data, source=source)


def _plain(v):
    if isinstance(v, Checked):
        return v.to_dict()
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if hasattr(v, "tolist"):
        return v.tolist()
    return v
