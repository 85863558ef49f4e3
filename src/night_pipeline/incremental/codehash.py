"""Fingerprints of the code a node runs.

Finer than a hash of the whole package: a node's code fingerprint covers

- its own function, as an AST (so comments and formatting do not count, a changed statement
  does), plus every top-level definition of the same module the function refers to, directly
  or through other such definitions (helpers, constants), plus the module's top-level
  statements that define no name (registrations and the like);
- every module of the project package those definitions use (found from the module's
  imports), as a whole, with everything *those* modules import from the project, transitively,
  and the ``__init__.py`` of every package on the way.

Editing one node function therefore re-runs that node and what lies downstream of it, but not
the other nodes of the same ``nodes.py``; editing a domain module re-runs every node that uses
it. Third-party libraries are not fingerprinted (upgrade them with a full run).
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
import inspect
import os
from collections.abc import Callable
from functools import lru_cache

from night_pipeline.incremental.fingerprint import combine


@lru_cache(maxsize=512)
def _parse(path: str, mtime_ns: int) -> ast.Module:
    del mtime_ns  # part of the cache key only
    with open(path, encoding="utf-8") as fh:
        return ast.parse(fh.read(), filename=path)


def _module_ast(path: str) -> ast.Module:
    return _parse(path, os.stat(path).st_mtime_ns)


@lru_cache(maxsize=1024)
def _module_summary(module: str, path: str, mtime_ns: int) -> tuple[str, tuple[str, ...]]:
    """A module's digest (its AST: comments and layout do not count) and every module its imports
    name: computed once per file version, since every node's closure walks the same modules."""
    tree = _parse(path, mtime_ns)
    is_pkg = os.path.basename(path) == "__init__.py"
    imported = tuple(dict.fromkeys(c for cands in _imports(tree, module, is_pkg).values() for c in cands))
    return hashlib.sha256(ast.dump(tree).encode()).hexdigest(), imported


def _summary(module: str, path: str) -> tuple[str, tuple[str, ...]]:
    return _module_summary(module, path, os.stat(path).st_mtime_ns)


@lru_cache(maxsize=64)
def _package_root(top: str) -> str | None:
    """The folder holding the top-level package ``top`` (found once; imports only ``top``)."""
    try:
        spec = importlib.util.find_spec(top)
    except (ImportError, ValueError, AttributeError):
        return None
    if spec is None or not spec.submodule_search_locations:
        return None
    return os.path.dirname(list(spec.submodule_search_locations)[0])


def _module_file(module: str) -> str | None:
    """The source file of ``module`` (``a/b/c.py`` or ``a/b/c/__init__.py`` under its top-level
    package's folder), found without importing anything: ``importlib.util.find_spec`` imports a
    module's parents, which for a candidate such as ``pkg.translation.base.Translator`` imports
    ``pkg.translation.base`` and with it torch — most of a no-op run's time."""
    top, *rest = module.split(".")
    root = _package_root(top)
    if root is None:
        return None
    base = os.path.join(root, top, *rest)
    for path in (base + ".py", os.path.join(base, "__init__.py")):
        if os.path.isfile(path):
            return path
    return None


def _resolve(module: str | None, level: int, current: str, is_package: bool) -> str | None:
    if level == 0:
        return module
    base = current.split(".")
    # a module's package is itself when it is a package's __init__
    base = base if is_package else base[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join([*base, module] if module else base)


def _imports(tree: ast.AST, current: str, is_package: bool) -> dict[str, list[str]]:
    """``local name -> candidate modules`` for every import statement anywhere in ``tree``."""
    names: dict[str, list[str]] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                local = alias.asname or alias.name.split(".")[0]
                target = alias.name if alias.asname else alias.name.split(".")[0]
                names.setdefault(local, []).extend({alias.name, target})
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(node.module, node.level, current, is_package)
            if base is None:
                continue
            for alias in node.names:
                local = alias.asname or alias.name
                names.setdefault(local, []).extend([f"{base}.{alias.name}", base])
    return names


def _in_package(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def _package_inits(module: str, package: str) -> list[str]:
    parts = module.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts)) if _in_package(".".join(parts[:i]), package)]


@lru_cache(maxsize=1024)
def _module_closure_cached(module: str, package: str, stamp: tuple) -> str:
    del stamp
    seen: set[str] = set()
    inits: set[str] = set()
    todo = [module]
    parts = []
    while todo:
        mod = todo.pop()
        if mod in seen or not _in_package(mod, package):
            continue
        seen.add(mod)
        path = _module_file(mod)
        if path is None:
            continue
        digest, imported = _summary(mod, path)
        parts.append(f"{mod}:{digest}")
        todo.extend(c for c in imported if _in_package(c, package) and _module_file(c) is not None)
        inits.update(_package_inits(mod, package))
    parts += [f"init {m}:{_file_hash(m)}" for m in sorted(inits - seen)]
    return combine(sorted(parts))


def _file_hash(module: str) -> str:
    """A package ``__init__`` on its own (not what it imports: a pipeline's ``__init__``
    imports its ``nodes.py`` whole, which would make every node depend on every other)."""
    path = _module_file(module)
    return "-" if path is None else _summary(module, path)[0]


def module_closure_fingerprint(module: str, package: str, stamp: tuple | None = None) -> str:
    """Fingerprint of a project module and every project module it imports, transitively
    (with the ``__init__.py`` of the packages on the way, each on its own)."""
    return _module_closure_cached(module, package, _package_stamp(package) if stamp is None else stamp)


def _package_stamp(package: str) -> tuple:
    """Size and modification time of each of the package's source files: invalidates the caches
    on an edit."""
    path = _module_file(package)
    if path is None:
        return ()
    stamp = []
    for d, _, files in os.walk(os.path.dirname(path)):
        for f in files:
            if f.endswith(".py"):
                st = os.stat(os.path.join(d, f))
                stamp.append((os.path.join(d, f), st.st_size, st.st_mtime_ns))
    return tuple(sorted(stamp))


def source_stamp(packages: tuple[str, ...]) -> str:
    """One digest of the packages' stamps: while it holds, every code fingerprint computed under it
    holds too, so a rerun can reuse them instead of parsing the package again (the stat-cache
    trust the data files get)."""
    return combine(f"{package}:{entry}" for package in packages
                   for entry in _package_stamp(package) or ("-",))


def callable_identity(func: Callable) -> str:
    """What names the code a node runs, before fingerprinting it: the function's module and
    qualified name and a partial's bound arguments."""
    extra = repr((func.args, sorted(func.keywords.items()))) if isinstance(func, functools.partial) else ""
    inner = _unwrap(func)
    qualname = getattr(inner, "__qualname__", getattr(inner, "__name__", repr(inner)))
    return f"{getattr(inner, '__module__', '')}:{qualname}:{extra}"


def _referenced_names(node: ast.AST) -> set[str]:
    out = set()
    for sub in ast.walk(node):
        if isinstance(sub, ast.Name):
            out.add(sub.id)
        elif isinstance(sub, ast.Attribute):
            base = sub
            while isinstance(base, ast.Attribute):
                base = base.value
            if isinstance(base, ast.Name):
                out.add(base.id)
    return out


def _defined_names(stmt: ast.stmt) -> list[str]:
    if isinstance(stmt, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
        return [stmt.name]
    if isinstance(stmt, ast.Assign):
        return [t.id for t in stmt.targets if isinstance(t, ast.Name)]
    if isinstance(stmt, ast.AnnAssign | ast.AugAssign) and isinstance(stmt.target, ast.Name):
        return [stmt.target.id]
    return []


def _unwrap(func: Callable) -> Callable:
    while True:
        if isinstance(func, functools.partial):
            func = func.func
            continue
        inner = getattr(func, "__wrapped__", None)
        if inner is None:
            return func
        func = inner


def function_fingerprint(func: Callable, package: str) -> str:
    """Fingerprint of the code ``func`` runs, as described in the module docstring.

    Functions from outside ``package`` are fingerprinted by their qualified name only; a
    function whose definition cannot be found (a lambda, code built at run time) falls back to
    its whole module with its imports.
    """
    extra = ""
    if isinstance(func, functools.partial):
        extra = repr((func.args, sorted(func.keywords.items())))
    func = _unwrap(func)
    module = getattr(func, "__module__", None) or ""
    qualname = getattr(func, "__qualname__", getattr(func, "__name__", repr(func)))
    if not _in_package(module, package):
        return combine(["external", module, qualname, extra])
    path = _module_file(module)
    if path is None:
        return combine(["unlocated", module, qualname, extra])
    tree = _module_ast(path)
    is_pkg = os.path.basename(path) == "__init__.py"
    top: dict[str, ast.stmt] = {}
    anonymous: list[ast.stmt] = []
    for stmt in tree.body:
        if isinstance(stmt, ast.Import | ast.ImportFrom):
            continue
        names = _defined_names(stmt)
        if names:
            for name in names:
                top[name] = stmt
        elif not (isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant)):
            anonymous.append(stmt)  # registrations and other top-level effects
    name = qualname.split(".")[0]
    stamp = _package_stamp(package)
    if name not in top or "<lambda>" in qualname or "<locals>" in qualname:
        return combine(["module", module_closure_fingerprint(module, package, stamp), qualname, extra])

    imports = _imports(tree, module, is_pkg)
    used_stmts: list[ast.stmt] = []
    used_modules: set[str] = set()
    todo = [top[name], *anonymous]
    seen: set[int] = set()
    while todo:
        stmt = todo.pop()
        if id(stmt) in seen:
            continue
        seen.add(id(stmt))
        used_stmts.append(stmt)
        for ref in _referenced_names(stmt):
            if ref in top:
                todo.append(top[ref])
            for cand in imports.get(ref, ()):
                if _in_package(cand, package) and _module_file(cand) is not None:
                    used_modules.add(cand)
    parts = sorted(ast.dump(s) for s in used_stmts)
    parts += sorted(f"{m}={module_closure_fingerprint(m, package, stamp)}" for m in used_modules)
    parts += [f"init {p}:{_file_hash(p)}" for p in _package_inits(module, package)]
    return combine(["function", module, qualname, extra, *parts])


def source_of(func: Callable) -> str:
    """The source text of a function, for messages (empty when unavailable)."""
    try:
        return inspect.getsource(_unwrap(func))
    except (OSError, TypeError):
        return ""
