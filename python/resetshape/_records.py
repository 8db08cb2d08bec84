"""Read-only views of the CLI's JSON: keys as attributes, lists of numbers as numpy arrays."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any, Dict, Iterator, List

import numpy as np


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def wrap(value: Any) -> Any:
    """A JSON value as Python sees it through a :class:`Record`.

    Objects become :class:`Record`; non-empty lists of numbers (or of lists of numbers)
    become float numpy arrays (``null`` entries become NaN); lists of objects become lists
    of :class:`Record`; everything else is returned as is.
    """
    if isinstance(value, dict):
        return Record(value)
    if isinstance(value, list):
        if value and all(_is_number(x) or x is None for x in value) and any(
            _is_number(x) for x in value
        ):
            return np.array([np.nan if x is None else x for x in value], dtype=float)
        if (
            value
            and all(isinstance(x, list) for x in value)
            and all(_is_number(y) for x in value for y in x)
        ):
            try:
                return np.array(value, dtype=float)
            except ValueError:  # ragged
                return [np.array(x, dtype=float) for x in value]
        return [wrap(x) for x in value]
    return value


class Record(Mapping):
    """A read-only view of one JSON object of the CLI's output.

    Keys are attributes and items (``d.cglp.fc_hz.nominal`` or
    ``d["cglp"]["fc_hz"]["nominal"]``), with the CLI's JSON names. Numbers are Python
    floats (counts stay ints), lists of numbers numpy arrays. :meth:`to_dict` gives the
    JSON object itself (a deep copy).
    """

    __slots__ = ("_data",)

    def __init__(self, data: Dict[str, Any]):
        object.__setattr__(self, "_data", data)

    def __getattr__(self, name: str) -> Any:
        data = object.__getattribute__(self, "_data")
        try:
            return wrap(data[name])
        except KeyError:
            raise AttributeError(
                f"{type(self).__name__} has no field `{name}` (fields: {', '.join(data)})"
            ) from None

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only")

    def __getitem__(self, key: str) -> Any:
        return wrap(self._data[key])

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __dir__(self) -> List[str]:
        return sorted(set(super().__dir__()) | set(self._data))

    def to_dict(self) -> Dict[str, Any]:
        """The JSON object as plain Python (dicts, lists, floats): a deep copy."""
        return copy.deepcopy(self._data)

    def __repr__(self) -> str:
        items = []
        for k, v in self._data.items():
            if isinstance(v, (dict, list)):
                items.append(f"{k}=…")
            else:
                items.append(f"{k}={v!r}")
        return f"{type(self).__name__}({', '.join(items)})"

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Record):
            return self._data == other._data
        if isinstance(other, Mapping):
            return self._data == dict(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]


def lookup(data: Mapping, path: str) -> Any:
    """``data["a"]["b"]`` for ``path = "a.b"`` (helper for tests and scripts)."""
    cur: Any = data
    for part in path.split("."):
        cur = cur[part]
    return cur
