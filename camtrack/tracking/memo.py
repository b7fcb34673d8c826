"""A small thread-safe least-recently-used store: what later plans reuse (clearance
rasters, slice tables, move verdicts)."""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

__all__ = ["SharedLRU"]

V = TypeVar("V")


class SharedLRU(Generic[V]):
    """Values by key, the least recently used dropped once their total size passes ``limit``
    (the newest is always kept).

    Parameters
    ----------
    limit : float
        The most total size.
    size : callable, optional
        A value's size (default 1: ``limit`` counts entries).

    Examples
    --------
    >>> store = SharedLRU(2)
    >>> store.get("a", list) is store.get("a", list)
    True
    >>> _ = store.get("b", list); _ = store.get("c", list)
    >>> len(store)
    2
    """

    def __init__(self, limit: float, size: Callable[[V], float] | None = None) -> None:
        self.limit = limit
        self._size = size or (lambda _: 1)
        self._items: OrderedDict[Hashable, V] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Hashable, make: Callable[[], V]) -> V:
        """The value of ``key``, made by ``make()`` (outside the lock) when missing; two threads
        that make it at once get the same value, the first stored."""
        with self._lock:
            found = self._items.get(key)
            if found is not None:
                self._items.move_to_end(key)
                return found
        made = make()
        with self._lock:
            found = self._items.setdefault(key, made)
            self._items.move_to_end(key)
            total = sum(self._size(v) for v in self._items.values())
            while total > self.limit and len(self._items) > 1:
                _, old = self._items.popitem(last=False)
                total -= self._size(old)
            return found

    def clear(self) -> None:
        with self._lock:
            self._items.clear()

    def __len__(self) -> int:
        with self._lock:
            return len(self._items)
