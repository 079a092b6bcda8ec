"""Sphinx glue for r2wrap's API pages: names resolve to where the reader finds them documented.

r2wrap documents each object once, under the public name a user imports (``r2wrap.EpisodeEnd``,
``r2wrap.sb3.R2Callback``), while its docstrings cite the defining module
(``r2wrap.episodes.episode_end``) or a helper that is not part of the public API
(``r2wrap.sb3.boundaries.broken_episodes``). This extension

- resolves a cross-reference to any r2wrap object to the page that documents that same object,
  whatever path the docstring used;
- renders a reference to an r2wrap object that exists but has no API entry as plain code,
  without a link (a name that does not exist at all still warns, so typos are caught);
- gives a module-level constant documented by ``autodata`` under its public name the ``#:``
  comment written beside its definition in the defining module;
- reads the first line of an attribute's or property's docstring as text, not as
  ``type: description``, and a field that reads ``L.`` as text, not as a list;
- shows a private base class (``_LearnStart``) as the public class it derives from;
- treats the names of one re-exported object as one target, not as an ambiguous reference.
"""

from __future__ import annotations

import functools
import importlib
import inspect
import pkgutil
import re
from typing import Any

from docutils import nodes
from sphinx.application import Sphinx
from sphinx.domains.python import PythonDomain
from sphinx.ext.napoleon.docstring import GoogleDocstring
from sphinx.pycode import ModuleAnalyzer
from sphinx.util.nodes import make_refnode

PACKAGE = "r2wrap"


def import_object(path: str) -> tuple[bool, Any]:
    """Import ``a.b.C.d`` as deep as modules go, then walk attributes; ``(found, object)``."""
    parts = path.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj: Any = importlib.import_module(".".join(parts[:cut]))
        except Exception:
            continue
        try:
            for attr in parts[cut:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return False, None
        return True, obj
    return False, None


def _unwrap(obj: Any) -> Any:
    return getattr(obj, "fget", None) or getattr(obj, "__func__", None) or obj


def _documented(app: Sphinx) -> dict[int, str]:
    """``id(object) -> documented full name`` for every r2wrap object of the Python domain."""
    env = app.env
    cached = getattr(env, "_r2wrap_documented", None)
    if cached is not None:
        return cached
    out: dict[int, str] = {}
    for name, entry in env.get_domain("py").objects.items():  # type: ignore[attr-defined]
        if not name.startswith(PACKAGE) or entry.aliased:
            continue
        found, obj = import_object(name)
        if found and not isinstance(obj, int | float | str | bool) and obj is not None:
            out.setdefault(id(_unwrap(obj)), name)
    env._r2wrap_documented = out  # type: ignore[attr-defined]
    return out


def _candidates(target: str, node: nodes.Element) -> list[str]:
    """The full paths a reference may mean: as written, or relative to the module/class in context."""
    names = [target.lstrip(".~")]
    module, klass = node.get("py:module"), node.get("py:class")
    if module:
        if klass:
            names.append(f"{module}.{klass}.{names[0]}")
        names.append(f"{module}.{names[0]}")
    return [n for n in names if n.startswith(PACKAGE)]


@functools.cache
def _modules(root: str) -> list[Any]:
    """``root`` and every module under it that imports (an optional extra may be missing)."""
    found, mod = import_object(root)
    if not found:
        return []
    out = [mod]
    for info in pkgutil.walk_packages(getattr(mod, "__path__", []), prefix=f"{root}."):
        try:
            out.append(importlib.import_module(info.name))
        except Exception:
            continue
    return out


def _short_name(name: str, module: str) -> list[Any]:
    """Objects called ``name`` (no dots): in ``module``'s package first, then anywhere in r2wrap.

    A docstring cites a helper of its own module by its short name, and the page that shows it
    documents it under the package that re-exports it, so the defining module is not known here.
    """
    package = module if hasattr(import_object(module)[1], "__path__") else module.rpartition(".")[0]
    for root in (package, PACKAGE):
        objects = [getattr(m, name) for m in _modules(root) if hasattr(m, name)]
        if objects:
            return objects
    return []


def resolve_missing(app: Sphinx, env: Any, node: nodes.Element, contnode: nodes.Element) -> nodes.Element | None:
    """``missing-reference``: link an r2wrap object to its API entry, or render it unlinked."""
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "")
    documented = _documented(app)
    py_objects = env.get_domain("py").objects
    objects: list[Any] = []
    for path in _candidates(target, node):
        found, obj = import_object(path)
        if found:
            objects.append(obj)
    short = target.lstrip(".~")
    if not objects and "." not in short:
        objects = _short_name(short, node.get("py:module") or PACKAGE)
    for obj in objects:
        name = documented.get(id(_unwrap(obj)))
        if name is not None:
            entry = py_objects[name]
            return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, name)
    exists = bool(objects)
    if exists:
        return contnode  # an r2wrap object without an API entry of its own: plain code, no link
    return None


def _attr_docs() -> dict[tuple[str, int], list[str]]:
    """``(name, id(value)) -> #: comment`` for every module-level constant of r2wrap's modules."""
    out: dict[tuple[str, int], list[str]] = {}
    root = importlib.import_module(PACKAGE)
    for info in pkgutil.walk_packages(root.__path__, prefix=f"{PACKAGE}."):
        try:
            module = importlib.import_module(info.name)
            docs = ModuleAnalyzer.for_module(info.name).find_attr_docs()
        except Exception:
            continue
        for (scope, attr), lines in docs.items():
            if scope == "" and hasattr(module, attr):
                out.setdefault((attr, id(getattr(module, attr))), list(lines))
    return out


_ATTR_DOCS: dict[tuple[str, int], list[str]] | None = None


def _is_type_doc(obj: Any, lines: list[str]) -> bool:
    """Whether ``lines`` are only the docstring of the value's type (``dict``'s, a dataclass's)."""
    type_doc = inspect.getdoc(type(obj))
    text = "\n".join(lines).strip()
    return not text or (type_doc is not None and text == type_doc.strip())


def fill_data_docs(app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    """``autodoc-process-docstring``: a constant re-exported by a package keeps its ``#:`` comment.

    Without one, the docstring of the value's type (``tuple``'s, ``dict``'s) is dropped: it says
    nothing about the constant.
    """
    global _ATTR_DOCS
    if what != "data" or not _is_type_doc(obj, lines):
        return
    if _ATTR_DOCS is None:
        _ATTR_DOCS = _attr_docs()
    lines[:] = _ATTR_DOCS.get((name.rsplit(".", 1)[-1], id(obj)), [])


def _attribute_docstring(self: GoogleDocstring) -> list[str]:
    """Napoleon's attribute parser without its ``type: description`` first line.

    r2wrap types its attributes and properties with annotations; their docstrings often open with
    ``ζ: the success rate ...``, which Napoleon would otherwise read as a type named "ζ".
    """
    lines = self._dedent(self._consume_to_end())
    return self._format_field("", "", type(self)(lines, self._config).lines())


# After Napoleon, whose ":param horizon:" is followed by the indented line "L.": docutils would
# read that lone "L." as an enumerated list.
_FIELD = re.compile(r"^\s*:[^:]+:\s*$")
_LETTER_ITEM = re.compile(r"^(\s*)([A-Za-z])\.(\s|$)")


def escape_letter_items(app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    """``autodoc-process-docstring``: a field whose text starts with one letter and a period is text, not a list."""
    for i in range(1, len(lines)):
        if _FIELD.match(lines[i - 1]):
            lines[i] = _LETTER_ITEM.sub(r"\1\2\\.\3", lines[i])


def public_bases(app: Sphinx, name: str, obj: Any, options: Any, bases: list[type]) -> None:
    """``autodoc-process-bases``: a private base class (``_LearnStart``) shows as its own public bases."""
    out: list[type] = []
    for base in bases:
        while base.__name__.startswith("_") and base.__bases__ and base.__bases__ != (object,):
            if len(base.__bases__) > 1:
                break
            base = base.__bases__[0]
        if base not in out:
            out.append(base)
    bases[:] = out


_find_obj = PythonDomain.find_obj


def find_one_object(self: PythonDomain, env: Any, modname: str, classname: str, name: str, *args: Any) -> Any:
    """``PythonDomain.find_obj``, where several names of one object (a re-export) are one match.

    ``r2wrap.MissingGammaError`` is also ``r2wrap.sb3.MissingGammaError``: a docstring that cites it
    by its short name would otherwise be "more than one target". The name nearest the citing module
    wins, then the shortest. Names of different objects stay ambiguous, and warn.
    """
    matches = _find_obj(self, env, modname, classname, name, *args)
    if len(matches) < 2 or not all(m[0].startswith(PACKAGE) for m in matches):
        return matches
    objects = [import_object(m[0]) for m in matches]
    if not all(found for found, _ in objects) or len({id(_unwrap(obj)) for _, obj in objects}) != 1:
        return matches
    near = [m for m in matches if modname and m[0].rpartition(".")[0] == modname.rpartition(".")[0]]
    return [min(near or matches, key=lambda m: len(m[0]))]


def setup(app: Sphinx) -> dict[str, Any]:
    PythonDomain.find_obj = find_one_object  # type: ignore[method-assign]
    GoogleDocstring._parse_attribute_docstring = _attribute_docstring  # type: ignore[method-assign]
    app.connect("missing-reference", resolve_missing, priority=900)
    # before napoleon (priority 500), so the comment is read as a Google-style docstring too
    app.connect("autodoc-process-docstring", fill_data_docs, priority=100)
    app.connect("autodoc-process-docstring", escape_letter_items, priority=600)
    app.connect("autodoc-process-bases", public_bases)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
