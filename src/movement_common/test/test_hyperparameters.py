"""Typed configurations (movement_common.hyperparameters): coercion, range checks, errors naming the setting,
the JSON form and its round trip, and the mapping view the recognizer base and the selection read."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from movement_common.hyperparameters import ConfigError, Hyperparameters, as_params, param, restore


@dataclass(frozen=True)
class Inner(Hyperparameters):
    kind: ClassVar[str] = 'inner'
    rate: float = param(2.0, 'a rate', above=0.0)
    on: bool = param(True, 'a switch')


_INNER = Inner()


@dataclass(frozen=True)
class Outer(Hyperparameters):
    kind: ClassVar[str] = 'outer'
    count: int = param(3, 'a count', low=1, high=10)
    mode: str = param('a', 'a mode', choices=('a', 'b'))
    weights: tuple[float, ...] = param((0.5,), 'fractions', above=0.0, below=1.0)
    pair: tuple[float, float] = param((1.0, 2.0), 'a pair')
    limit: float | None = param(None, 'an optional limit', low=0.0)
    inner: Inner | None = param(_INNER, 'a sub-configuration')  # noqa: RUF009 - frozen, immutable

    def check(self) -> None:
        if self.pair[0] > self.pair[1]:
            raise ConfigError('pair must be ordered', 'pair')


def test_values_are_coerced_to_their_declared_types():
    c = Outer(count=4.0, weights=[0.25, 0.75], pair=np.array([1, 3]), limit=2, inner={'rate': 5})
    assert c.count == 4 and type(c.count) is int
    assert c.weights == (0.25, 0.75) and c.pair == (1.0, 3.0) and type(c.pair[0]) is float
    assert c.limit == 2.0 and type(c.limit) is float
    assert c.inner == Inner(rate=5.0)
    assert Outer(count=np.int64(2)).count == 2 and Outer(inner=None).inner is None


@pytest.mark.parametrize('overrides, name, text', [
    ({'cnt': 1}, 'cnt', "unknown outer option 'cnt'; the options are count, mode"),
    ({'count': '3'}, 'count', "count must be an integer, not '3' (str)"),
    ({'count': True}, 'count', 'count must be an integer, not True (bool)'),
    ({'count': 2.5}, 'count', 'count must be an integer'),
    ({'count': 11}, 'count', 'count must be at least 1 and at most 10, not 11'),
    ({'mode': 'c'}, 'mode', "mode must be one of a, b, not 'c'"),
    ({'mode': 1}, 'mode', 'mode must be a text'),
    ({'weights': [0.5, 1.0]}, 'weights', 'weights[1] must be above 0.0 and below 1.0, not 1.0'),
    ({'weights': 'ab'}, 'weights', 'weights must be a list of numbers'),
    ({'pair': [1.0]}, 'pair', 'pair must be a list of 2 numbers'),
    ({'pair': [3.0, 1.0]}, 'pair', 'pair must be ordered'),
    ({'limit': -1.0}, 'limit', 'limit must be at least 0.0'),
    ({'limit': float('inf')}, 'limit', 'limit must be a finite number'),
    ({'inner': {'rate': 0}}, 'inner.rate', 'inner: rate must be above 0.0'),
    ({'inner': {'fast': 1}}, 'inner.fast', "inner: unknown inner option 'fast'"),
    ({'inner': 'yes'}, 'inner', 'inner must be inner options (a mapping)'),
])
def test_a_wrong_setting_is_one_error_naming_it(overrides, name, text):
    with pytest.raises(ConfigError) as caught:
        Outer().replace(**overrides)
    assert caught.value.name == name
    assert text in str(caught.value)


def test_json_form_round_trip_and_partial_sub_configurations():
    c = Outer(count=5, weights=(0.1, 0.2), inner=Inner(rate=3.0, on=False))
    params = c.get_params()
    assert params == {'count': 5, 'mode': 'a', 'weights': [0.1, 0.2], 'pair': [1.0, 2.0], 'limit': None,
                      'inner': {'rate': 3.0, 'on': False}}
    assert Outer.from_params(json.loads(json.dumps(params))) == c
    assert c.replace(inner={'on': True}).inner == Inner(rate=3.0, on=True)  # only what the dict names
    assert Outer.from_params({'count': 2}) == Outer(count=2)  # what is left out takes the defaults
    assert Outer.from_params({'count': 2}, base=c) == c.replace(count=2)
    with pytest.raises(ConfigError, match='mapping'):
        Outer.from_params([('count', 2)])  # type: ignore[arg-type]


def test_the_mapping_view_is_the_json_form_and_read_only():
    c = Outer()
    assert dict(c) == c.get_params() and {**c} == c.get_params() and len(c) == 6
    assert c['weights'] == [0.5] and c.get('absent', 7) == 7 and 'count' in c
    for absent in ('absent', 'kind'):  # a class constant is no setting
        with pytest.raises(KeyError):
            c[absent]
    with pytest.raises(TypeError):
        c['count'] = 4  # type: ignore[index]
    with pytest.raises(AttributeError):
        c.count = 4  # type: ignore[misc]
    assert hash(c) == hash(Outer())
    assert Outer.field_docs()['limit'] == 'an optional limit'


def test_restore_validates_typed_configurations_and_merges_plain_dicts():
    assert restore(Outer(), {'count': 2}) == Outer(count=2)
    with pytest.raises(ConfigError, match='count'):
        restore(Outer(), {'count': 'two'})
    assert restore({'k': 1, 'm': 2}, {'m': 3, 'n': 4}) == {'k': 1, 'm': 3, 'n': 4}
    assert as_params(Outer()) == Outer().get_params() and as_params({'k': 1}) == {'k': 1}
