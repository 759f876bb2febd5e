"""Name -> implementation registries, so that a new trajectory kind, fault kind, feature kind,
model or task is one registered function or class plus one YAML file."""

from __future__ import annotations

from typing import Callable, Dict, Generic, Iterator, TypeVar

T = TypeVar("T")


class Registry(Generic[T]):
    """A named table of implementations. ``get`` fails with a one-line ``ValueError`` that names
    the unknown key and lists what is allowed."""

    def __init__(self, kind: str):
        self.kind = kind
        self._items: Dict[str, T] = {}

    def register(self, name: str) -> Callable[[T], T]:
        def deco(obj: T) -> T:
            if name in self._items:
                raise ValueError(f"{self.kind} {name!r} is registered twice")
            self._items[name] = obj
            return obj

        return deco

    def get(self, name: str) -> T:
        try:
            return self._items[name]
        except (KeyError, TypeError):
            raise ValueError(
                f"unknown {self.kind} {name!r}; allowed: {', '.join(sorted(self._items))}"
            ) from None

    def build(self, name: str, *args, **params):
        """The implementation ``name`` called with ``args`` and ``params``; a wrong parameter is a
        one-line ``ValueError`` naming the kind."""
        impl = self.get(name)
        try:
            return impl(*args, **params)
        except TypeError as exc:
            raise ValueError(f"{self.kind} {name!r}: {exc}") from None

    def names(self) -> list[str]:
        return sorted(self._items)

    def __contains__(self, name: object) -> bool:
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())
