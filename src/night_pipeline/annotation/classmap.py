"""The class map: canonical classes, aliases, static/dynamic roles and ignored classes."""

from __future__ import annotations

from dataclasses import dataclass, field


class UnknownClassError(ValueError):
    """A label's class is neither canonical, an alias, nor ignored."""


def _norm(name: str) -> str:
    return str(name).strip().lower()


@dataclass
class ClassMap:
    """Resolves label names to canonical classes.

    ``classes``: canonical names in label order (index i -> label i + 1). ``aliases``: other spellings
    (case-insensitive) -> canonical. ``static`` / ``dynamic``: the semantic role of each class (a class
    in neither is dynamic when ``unlisted_dynamic``, as "whatever else a dataset labels" moves).
    ``ignore``: names dropped on import (counted in the report).
    """

    classes: list[str]
    aliases: dict[str, str] = field(default_factory=dict)
    static: list[str] = field(default_factory=list)
    dynamic: list[str] = field(default_factory=list)
    ignore: list[str] = field(default_factory=list)
    unlisted_dynamic: bool = True

    def __post_init__(self):
        if not self.classes:
            raise ValueError("class_map: 'classes' is empty")
        if len(set(map(_norm, self.classes))) != len(self.classes):
            raise ValueError(f"class_map: duplicate canonical classes in {self.classes}")
        canon = {_norm(c): c for c in self.classes}
        for alias, target in self.aliases.items():
            if _norm(target) not in canon:
                raise ValueError(f"class_map: alias {alias!r} points to {target!r}, which is not in classes")
        for role in ("static", "dynamic"):
            bad = [c for c in getattr(self, role) if _norm(c) not in canon]
            if bad:
                raise ValueError(f"class_map: {role} lists {bad}, which are not in classes")
        both = {_norm(c) for c in self.static} & {_norm(c) for c in self.dynamic}
        if both:
            raise ValueError(f"class_map: {sorted(both)} are both static and dynamic")
        clash = {_norm(c) for c in self.ignore} & (set(canon) | {_norm(a) for a in self.aliases})
        if clash:
            raise ValueError(f"class_map: {sorted(clash)} are ignored but also canonical or aliased")
        self._lookup = {**canon, **{_norm(a): canon[_norm(t)] for a, t in self.aliases.items()}}
        self._ignored = {_norm(c) for c in self.ignore}

    @classmethod
    def from_params(cls, params: dict) -> ClassMap:
        known = {"classes", "aliases", "static", "dynamic", "ignore", "unlisted_dynamic"}
        unknown = set(params) - known
        if unknown:
            raise ValueError(f"class_map: unknown keys {sorted(unknown)}; expected {sorted(known)}")
        return cls(
            classes=list(params.get("classes") or []),
            aliases=dict(params.get("aliases") or {}),
            static=list(params.get("static") or []),
            dynamic=list(params.get("dynamic") or []),
            ignore=list(params.get("ignore") or []),
            unlisted_dynamic=bool(params.get("unlisted_dynamic", True)),
        )

    def resolve(self, name: str, where: str = "") -> str | None:
        """Canonical name, ``None`` for an ignored class; raises ``UnknownClassError`` otherwise."""
        key = _norm(name)
        if key in self._lookup:
            return self._lookup[key]
        if key in self._ignored:
            return None
        raise UnknownClassError(
            f"unknown class {name!r}{' in ' + where if where else ''}: add it to annotation.class_map "
            f"classes, aliases (e.g. {name!r}: {self.classes[0]!r}) or ignore"
        )

    def label(self, canonical: str) -> int:
        """1-based label index of a canonical class."""
        return self.classes.index(canonical) + 1

    def role(self, canonical: str) -> str:
        """``static`` or ``dynamic``."""
        if canonical in self.static:
            return "static"
        if canonical in self.dynamic or self.unlisted_dynamic:
            return "dynamic"
        return "static"

    def categories(self) -> list[dict]:
        """COCO categories, ``supercategory`` holding the role."""
        return [{"id": i + 1, "name": c, "supercategory": self.role(c)} for i, c in enumerate(self.classes)]
