"""Scenario limits and the field checks every record uses (each error names its field path)."""
from __future__ import annotations

import difflib
import math
import numbers
import re
from collections.abc import Mapping, Sequence
from enum import Enum
from typing import Final, TypeVar


from rudder_fd.errors import ScenarioError
from rudder_fd.fins import FINS


MAX_DURATION_S: Final[float] = 86400.0      # longest scenario (s), 24 h
MAX_DEPTH_M: Final[float] = 300.0           # deepest depth setpoint (m)
MAX_SPEED_MPS: Final[float] = 4.0           # fastest speed setpoint (m/s)
MAX_OFFSET_DEG: Final[float] = 40.0         # largest deflection fault, the rudder limit (deg), Table 2
MAX_RATE_HZ: Final[float] = 100.0           # fastest topic rate (Hz)
MAX_DISTANCE_M: Final[float] = 100_000.0    # largest leg, spacing or waypoint distance (m)

FAULT_SPEC_FORMAT: Final[str] = 'FIN:TYPE[:VALUE]@ONSET_S'

_E = TypeVar('_E', bound=Enum)
_R = TypeVar('_R')

_TOPIC_NAME: Final[re.Pattern[str]] = re.compile(r'/?[A-Za-z_][A-Za-z0-9_]*(?:/[A-Za-z_][A-Za-z0-9_]*)*')
"""ROS 2 topic name (rcl rules): '/' separated tokens of [A-Za-z0-9_], none starting with a
digit, no empty token, no trailing '/'; repeated underscores are checked separately."""

class _FieldError(ScenarioError):
    """A :class:`ScenarioError` that knows the field path it is about, to be prefixed."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f'{path}: {reason}' if path else reason)
        self.path = path
        self.reason = reason

    def __reduce__(self) -> tuple[type[_FieldError], tuple[str, str]]:
        return type(self), (self.path, self.reason)

    def under(self, prefix: str) -> _FieldError:
        """The same error seen from the record that holds ``prefix``."""
        return _FieldError(_join(prefix, self.path), self.reason)


# --- value checks (raise _FieldError, return the normalised value) --------------------------

def _join(prefix: str, name: str) -> str:
    if not prefix or not name:
        return prefix or name
    return f'{prefix}{name}' if name.startswith('[') else f'{prefix}.{name}'


def _fmt(x: float) -> str:
    """A number as a user typed it: 300 not 300.0, and exact (repr) otherwise."""
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


def _describe(value: object) -> str:
    """Short, one-line description of a value of the wrong kind (YAML words)."""
    if value is None:
        return 'null'
    if isinstance(value, bool):
        return f'{str(value).lower()} (a boolean)'
    if isinstance(value, str):
        text = value if len(value) <= 40 else value[:37] + '...'
        return f'{text!r} (a string)'
    if isinstance(value, Mapping):
        return 'a mapping'
    if isinstance(value, (list, tuple)):
        return 'a list'
    if isinstance(value, numbers.Real):
        return _fmt(float(value))
    return f'a {type(value).__name__}'


def _is_number(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _number(value: object, path: str, *, gt: float | None = None, ge: float | None = None,
            lt: float | None = None, le: float | None = None) -> float:
    """A finite real number within the given bounds, as float."""
    if not _is_number(value):
        raise _FieldError(path, f'must be a number, got {_describe(value)}')
    x = float(value)  # type: ignore[arg-type]
    if not math.isfinite(x):
        raise _FieldError(path, f'must be a finite number, got {x!r}')
    bounds = [f'{op} {_fmt(float(b))}' for op, b in (('>', gt), ('>=', ge), ('<', lt), ('<=', le))
              if b is not None]
    if ((gt is not None and not x > gt) or (ge is not None and not x >= ge)
            or (lt is not None and not x < lt) or (le is not None and not x <= le)):
        raise _FieldError(path, f'must be {" and ".join(bounds)}, got {_fmt(x)}')
    return x


def _optional_number(value: object, path: str, **bounds: float) -> float | None:
    return None if value is None else _number(value, path, **bounds)


def _integer(value: object, path: str, *, ge: int, le: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise _FieldError(path, f'must be an integer, got {_describe(value)}')
    n = int(value)
    if not ge <= n <= le:
        raise _FieldError(path, f'must be >= {ge} and <= {le}, got {n}')
    return n


def _angle(value: object, path: str) -> float:
    return _number(value, path, ge=-360.0, le=360.0)


def _optional_angle(value: object, path: str) -> float | None:
    return None if value is None else _angle(value, path)


def _text(value: object, path: str, *, empty: bool = False) -> str:
    if not isinstance(value, str):
        raise _FieldError(path, f'must be a string, got {_describe(value)}')
    if '\n' in value.strip() or '\r' in value:
        raise _FieldError(path, 'must be a single line')
    if not empty and not value.strip():
        raise _FieldError(path, 'must not be empty')
    return value.strip()


def _enum(cls: type[_E], value: object, path: str, what: str) -> _E:
    if isinstance(value, cls):
        return value
    choices = ', '.join(m.value for m in cls)
    if not isinstance(value, str):
        raise _FieldError(path, f'must be one of {choices}, got {_describe(value)}')
    try:
        return cls(value)
    except ValueError:
        raise _FieldError(path, f'unknown {what} {value!r}{_did_you_mean(value, [m.value for m in cls])}; '
                                f'{what}s are {choices}') from None


def _fin(value: object, path: str) -> str:
    if not isinstance(value, str):
        raise _FieldError(path, f'must be a fin name ({", ".join(FINS)}), got {_describe(value)}')
    if value not in FINS:
        raise _FieldError(path, f'unknown fin {value!r}; fins are {", ".join(FINS)}')
    return value


def _did_you_mean(word: str, choices: Sequence[str]) -> str:
    close = difflib.get_close_matches(word, choices, n=2)
    return f' (did you mean {" or ".join(repr(c) for c in close)}?)' if close else ''


def _set(obj: object, name: str, value: object) -> None:
    """Normalise a field of a frozen dataclass in ``__post_init__``."""
    object.__setattr__(obj, name, value)


def _instance(value: object, cls: type, path: str) -> None:
    if not isinstance(value, cls):
        raise _FieldError(path, f'must be a {cls.__name__}, got {_describe(value)}')
