"""Typed, validated recognizer configurations: frozen dataclasses whose fields say type, default, range and why.

A recognizer's configuration is what a user sets (a keyword of the recognizer, a stored model file, an
alternative of the selection grid) and what a model file records. As a plain dict it accepted anything and
failed, if at all, deep inside training. A :class:`Hyperparameters` subclass declares each setting once, with
:func:`param` (default, one-line doc, range or choices); validation is :meth:`Hyperparameters.__post_init__`,
the one place where a wrong key, a wrong type or a value out of range becomes a :class:`ConfigError` that
names the setting.

The estimator conventions of scikit-learn and hmmlearn: :meth:`~Hyperparameters.get_params` gives the plain
JSON form (what model files hold and what the selection grid's alternatives are written in),
:meth:`~Hyperparameters.replace` makes a validated copy with some settings changed, and
:meth:`~Hyperparameters.from_params` reads the JSON form back (``from_params(c.get_params()) == c``).

A configuration is also a read-only mapping of its JSON form (``config['n_states']``, ``config.get(...)``,
``{**config}``), so :class:`~movement_common.recognizer.Recognizer` and :mod:`movement_common.selection` read
typed configurations and the plain dicts of recognizers that have none yet the same way.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from types import NoneType, UnionType
from typing import Any, ClassVar, TypeVar

import numpy as np

H = TypeVar('H', bound='Hyperparameters')


class ConfigError(ValueError):
    """A configuration setting that does not exist, has the wrong type or is out of range; ``name`` is the
    setting (``online.lag`` for one of a sub-configuration), None for an error of the whole configuration."""

    def __init__(self, message: str, name: str | None = None):
        super().__init__(message)
        self.name = name


def param(default: Any, doc: str, *, low: float | None = None, high: float | None = None,
          above: float | None = None, below: float | None = None, choices: tuple[str, ...] | None = None) -> Any:
    """A configuration field: its default, a one-line doc, and its range (``low``/``high`` inclusive,
    ``above``/``below`` exclusive; for a tuple every element) or ``choices`` (texts)."""
    return dataclasses.field(default=default, metadata={'doc': doc, 'low': low, 'high': high, 'above': above,
                                                         'below': below, 'choices': choices})


@dataclass(frozen=True)
class Hyperparameters(Mapping):
    """Base of typed configurations; subclasses are frozen dataclasses of :func:`param` fields."""

    #: What the settings are called in messages ("unknown hmm option 'n_stats'").
    kind: ClassVar[str] = 'recognizer'

    def __post_init__(self) -> None:
        hints = _hints(type(self))
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, _coerce(f.name, getattr(self, f.name), hints[f.name], f.metadata))
        self.check()

    def check(self) -> None:
        """Rules between settings (subclasses); raise :class:`ConfigError`."""

    # -- the estimator conventions ---------------------------------------------------------------------
    @classmethod
    def field_docs(cls) -> dict[str, str]:
        """Each setting's one-line doc, in declaration order."""
        return {f.name: f.metadata.get('doc', '') for f in dataclasses.fields(cls)}

    def get_params(self) -> dict[str, Any]:
        """The JSON form: tuples as lists, sub-configurations as dicts (``None`` stays ``None``)."""
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}

    @classmethod
    def from_params(cls: type[H], params: Mapping[str, Any], base: H | None = None) -> H:
        """A configuration from (JSON-form) ``params``; settings they leave out are ``base``'s, or the
        defaults. A key that is no setting is a :class:`ConfigError` naming it."""
        if not isinstance(params, Mapping):
            raise ConfigError(f'{cls.kind} options must be a mapping of names to values, not '
                              f'{type(params).__name__}')
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(str(k) for k in params if k not in names)
        if unknown:
            raise ConfigError(f'unknown {cls.kind} option{"s" if len(unknown) > 1 else ""} '
                              f'{", ".join(map(repr, unknown))}; the options are {", ".join(names)}', unknown[0])
        values = {}
        for name in names:
            value = params[name] if name in params else (getattr(base, name) if base is not None else _MISSING)
            if value is _MISSING:
                continue
            current = getattr(base, name, None) if base is not None else None
            sub = _sub_config(_hints(cls)[name])
            if sub is not None and isinstance(value, Mapping) and not isinstance(value, Hyperparameters):
                value = _nested(name, sub.from_params, value, current if isinstance(current, sub) else None)
            values[name] = value
        return cls(**values)

    def replace(self: H, **overrides: Any) -> H:
        """A validated copy with ``overrides`` (JSON form or typed values) in place of these settings; a
        sub-configuration given as a dict changes only the settings it names."""
        return type(self).from_params(overrides, base=self)

    def restored(self: H, stored: Mapping[str, Any]) -> H:
        """The configuration a model file ``stored``, over this one (settings the file predates keep this
        one's). Subclasses adapt what older files meant."""
        return type(self).from_params(stored, base=self)

    # -- read-only mapping of the JSON form ------------------------------------------------------------
    def __getitem__(self, key: str) -> Any:
        if not isinstance(key, str) or key not in _names(type(self)):  # (__dataclass_fields__ has ClassVars too)
            raise KeyError(key)
        return _plain(getattr(self, key))

    def __iter__(self) -> Iterator[str]:
        return iter(f.name for f in dataclasses.fields(self))

    def __len__(self) -> int:
        return len(dataclasses.fields(self))


def as_params(config: Mapping[str, Any]) -> dict[str, Any]:
    """The JSON form of any recognizer configuration: a typed one's :meth:`~Hyperparameters.get_params`, a plain
    dict copied."""
    return config.get_params() if isinstance(config, Hyperparameters) else dict(config)


def restore(config: Mapping[str, Any], stored: Mapping[str, Any]) -> Mapping[str, Any]:
    """``config`` (a named configuration) with the settings a model file ``stored`` over it: a typed configuration
    validates them (:meth:`Hyperparameters.restored`), a plain dict takes them as they are."""
    if isinstance(config, Hyperparameters):
        return config.restored(stored)
    return {**config, **stored}


_MISSING = object()


def _hints(cls: type) -> dict[str, Any]:
    cache = cls.__dict__.get('_hint_cache')
    if cache is None:
        cache = typing.get_type_hints(cls)
        type.__setattr__(cls, '_hint_cache', cache)
    return cache


def _names(cls: type) -> frozenset[str]:
    return frozenset(f.name for f in dataclasses.fields(cls))


def _sub_config(tp: Any) -> type[Hyperparameters] | None:
    """The Hyperparameters class of a field typed ``X`` or ``X | None``, else None."""
    for arg in (typing.get_args(tp) if isinstance(tp, UnionType) else (tp,)):
        if isinstance(arg, type) and issubclass(arg, Hyperparameters):
            return arg
    return None


def _plain(value: Any) -> Any:
    if isinstance(value, Hyperparameters):
        return value.get_params()
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def _describe(tp: Any) -> str:
    if tp is bool:
        return 'true or false'
    if tp is int:
        return 'an integer'
    if tp is float:
        return 'a number'
    if tp is str:
        return 'a text'
    if isinstance(tp, type) and issubclass(tp, Hyperparameters):
        return f'{tp.kind} options (a mapping)'
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f'a list of {_describe(args[0]).removeprefix("a ").removeprefix("an ")}s'
        return f'a list of {len(args)} {_describe(args[0]).removeprefix("a ").removeprefix("an ")}s'
    return str(tp)


def _coerce(name: str, value: Any, tp: Any, meta: Mapping[str, Any]) -> Any:
    """``value`` as type ``tp`` (ints for floats, integral floats for ints, lists for tuples), checked against
    the field's range or choices; anything else is a ConfigError naming the field."""
    if isinstance(tp, UnionType):
        args = typing.get_args(tp)
        if value is None and NoneType in args:
            return None
        (inner,) = [a for a in args if a is not NoneType]
        return _coerce(name, value, inner, meta)
    if isinstance(tp, type) and issubclass(tp, Hyperparameters):
        if isinstance(value, tp):
            return value
        if isinstance(value, Mapping):
            return _nested(name, tp.from_params, value)
        raise _wrong(name, value, tp)
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        if isinstance(value, str | bytes | Mapping) or not isinstance(value, typing.Sequence | np.ndarray):
            raise _wrong(name, value, tp)
        items = list(value)
        if not (len(args) == 2 and args[1] is Ellipsis) and len(items) != len(args):
            raise _wrong(name, value, tp)
        inner = args[0]
        return tuple(_coerce(f'{name}[{i}]', v, inner, meta) for i, v in enumerate(items))
    if tp is bool:
        if isinstance(value, bool | np.bool_):
            return bool(value)
        raise _wrong(name, value, tp)
    if tp is str:
        if not isinstance(value, str):
            raise _wrong(name, value, tp)
        choices = meta.get('choices')
        if choices and value not in choices:
            raise ConfigError(f'{name} must be one of {", ".join(choices)}, not {value!r}', name.split('[')[0])
        return value
    if tp is int:
        if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.integer | np.floating):
            raise _wrong(name, value, tp)
        if isinstance(value, float | np.floating) and not (math.isfinite(value) and float(value).is_integer()):
            raise _wrong(name, value, tp)
        value = int(value)
    elif tp is float:
        if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.integer | np.floating):
            raise _wrong(name, value, tp)
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f'{name} must be a finite number, not {value!r}', name.split('[')[0])
    else:  # pragma: no cover - a field type this module does not know is a programming error
        raise TypeError(f'{name}: unsupported configuration type {tp!r}')
    _check_range(name, value, meta)
    return value


def _check_range(name: str, value: float, meta: Mapping[str, Any]) -> None:
    low, high, above, below = (meta.get(k) for k in ('low', 'high', 'above', 'below'))
    ok = ((low is None or value >= low) and (above is None or value > above)
          and (high is None or value <= high) and (below is None or value < below))
    if not ok:
        wanted = ' and '.join(text for bound, text in ((low, f'at least {low}'), (above, f'above {above}'),
                                                       (high, f'at most {high}'), (below, f'below {below}'))
                              if bound is not None)
        raise ConfigError(f'{name} must be {wanted}, not {value!r}', name.split('[')[0])


def _nested(name: str, make: Callable[..., H], *args: Any) -> H:
    """A sub-configuration ``make(*args)``, its errors named from the outer configuration (``online.lag``)."""
    try:
        return make(*args)
    except ConfigError as exc:
        raise ConfigError(f'{name}: {exc}', f'{name}.{exc.name}' if exc.name else name) from None


def _wrong(name: str, value: Any, tp: Any) -> ConfigError:
    return ConfigError(f'{name} must be {_describe(tp)}, not {value!r} ({type(value).__name__})', name.split('[')[0])
