"""GUI inputs whose values from a browser are checked before use.

viser stores whatever a client sends (a dropdown value that is no option, a slider at 1e9, a 40 MB text) and
then calls the control's callbacks. A Checked control keeps the last valid value, puts it back on the page when
a client sends anything else, and only then tells its callback; the rest of the viewer reads `checked.value`.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterable
from typing import Any, Generic, TypeVar

import viser

Validator = Callable[[Any], bool]
Handle = TypeVar("Handle", bound=viser.GuiInputHandle)


class Checked(Generic[Handle]):
    """A viser input handle with a validator; `value` is always the last value that passed it."""

    def __init__(self, handle: Handle, valid: Validator,
                 on_change: Callable[[viser.GuiEvent], None] | None = None) -> None:
        self.handle, self._valid = handle, valid
        self._value = handle.value
        self._lock = threading.RLock()  # putting a value back calls the callbacks again, on this thread
        self._callbacks = [on_change] if on_change is not None else []
        handle.on_update(self._updated)

    @property
    def value(self) -> Any:
        """The last valid value."""
        return self._value

    @value.setter
    def value(self, value: Any) -> None:
        if not self._valid(value):
            raise ValueError(f"{value!r} is not a valid value for {self.handle.label}")
        self._value = value
        self.handle.value = value  # type: ignore[misc]  # viser's value setter is not beside its getter: mypy misses it

    def __getattr__(self, name: str) -> Any:
        # Everything but the value (options, label, disabled...) is the handle's own.
        return getattr(self.handle, name)

    def on_update(self, callback: Callable[[viser.GuiEvent], None]) -> None:
        """Calls `callback` after each valid change."""
        self._callbacks.append(callback)

    def _updated(self, event: viser.GuiEvent) -> None:
        with self._lock:
            value = self.handle.value
            if not self._valid(value):
                self.handle.value = self._value  # type: ignore[misc]  # back on every page (viser's setter, as above)
                return
            self._value = value
        for callback in self._callbacks:
            callback(event)


def one_of(options: Iterable[Any] | Callable[[], Iterable[Any]]) -> Validator:
    """Valid when the value is one of `options` (or of what the callable returns at the time)."""
    if callable(options):
        return lambda value: isinstance(value, str) and value in tuple(options())
    fixed = tuple(options)
    return lambda value: isinstance(value, str) and value in fixed


def number_in(low: float, high: float, integer: bool = False) -> Validator:
    """Valid when the value is a finite number from `low` to `high` (a whole one if `integer`)."""
    def valid(value: Any) -> bool:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return False
        return low <= value <= high and (not integer or float(value).is_integer())
    return valid


def colour(value: Any) -> bool:
    """Valid when the value is three whole numbers from 0 to 255."""
    return (isinstance(value, tuple) and len(value) == 3
            and all(isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 255 for v in value))


def boolean(value: Any) -> bool:
    """Valid when the value is True or False."""
    return isinstance(value, bool)


def text_up_to(limit: int) -> Validator:
    """Valid when the value is text of at most `limit` characters."""
    return lambda value: isinstance(value, str) and len(value) <= limit
