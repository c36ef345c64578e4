"""Methods from outside the project: installed entry points and ``module:factory`` specs.

A method name given to the evaluator resolves, in this order, to

1. a built-in method of :data:`inc3d.methods.METHODS` (``incremental3d``, ``passthrough``, ...);
2. ``module:factory`` (the name contains a colon): ``factory`` is imported from the importable
   module ``module`` (dots allowed on both sides: ``pkg.sub:Cls.make``);
3. an entry point of the group :data:`ENTRY_POINT_GROUP` (``inc3d.methods``) of an installed
   package, by the entry point's name.

The factory contract (docs/methods.md):

``factory(*, assets, checkpoint_dir, category) -> Generator``

- ``assets``: the :class:`inc3d.assets.AssetDatabase` of the session (retrieval by
  ``assets.retrieve(cls, feature)`` or ``assets.best_fit(cls, size)``; meshes by ``assets.mesh(id)``).
- ``checkpoint_dir``: ``str``, the ``--checkpoints`` directory (a plug-in may keep its weights there).
- ``category``: ``str``, the room category of the session (``bedroom``, ``livingroom``,
  ``diningroom`` or ``all``; a log from a robot may carry another name).

Only the keyword arguments that the factory's signature accepts are passed (a factory with
``**kwargs`` receives all three), so a factory that needs none of them may take none, and future
arguments never break an old plug-in. The factory returns a new :class:`inc3d.methods.Generator`
(a subclass, or any object with callable ``reset``, ``apply`` and ``scene``), one per evaluation unit.

Errors: :class:`PluginError` names the plug-in and what went wrong (not installed, import error,
not callable, not a Generator).
"""

from __future__ import annotations

import importlib
import importlib.metadata
import inspect
from typing import Callable

from inc3d.methods.base import METHODS, Generator

#: entry-point group that installed packages declare their methods under
ENTRY_POINT_GROUP = "inc3d.methods"
#: the keyword arguments a factory may accept
FACTORY_KWARGS = ("assets", "checkpoint_dir", "category")


class PluginError(ValueError):
    """A method plug-in that cannot be found, imported or built; the message names it."""


def installed_methods() -> dict[str, str]:
    """Entry points of the group ``inc3d.methods``: name -> ``module:attr`` (sorted by name)."""
    eps = importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)
    return {ep.name: ep.value for ep in sorted(eps, key=lambda e: e.name)}


def available_methods() -> list[str]:
    """Built-in method names followed by installed plug-in names."""
    return [*METHODS, *(n for n in installed_methods() if n not in METHODS)]


def _import_spec(spec: str, what: str) -> Callable:
    module_name, _, attr = spec.partition(":")
    if not module_name or not attr:
        raise PluginError(f"method {what!r}: expected 'module:factory', got {spec!r}")
    try:
        obj = importlib.import_module(module_name)
    except Exception as e:  # noqa: BLE001 - any import failure of foreign code is the plug-in's error
        raise PluginError(f"method {what!r}: cannot import module {module_name!r} "
                          f"({type(e).__name__}: {e})") from e
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise PluginError(f"method {what!r}: module {module_name!r} has no attribute {attr!r}") from None
    if not callable(obj):
        raise PluginError(f"method {what!r}: {spec!r} is a {type(obj).__name__}, not a callable factory")
    return obj


def resolve_factory(name: str) -> Callable:
    """The factory of a non-built-in method name (``module:factory`` or an entry-point name).

    Raises:
        PluginError: unknown name (lists the built-in and installed methods), import error, not callable.
    """
    if ":" in name:
        return _import_spec(name, name)
    installed = installed_methods()
    if name not in installed:
        raise PluginError(f"unknown method {name!r}; expected one of: {', '.join(available_methods())} "
                          f"(or module:factory, or a package declaring an {ENTRY_POINT_GROUP!r} entry point)")
    return _import_spec(installed[name], name)


def check_method(name: str) -> None:
    """Fail early (before any log is read) when ``name`` cannot resolve; a built-in is always fine."""
    if name not in METHODS:
        resolve_factory(name)


def is_generator(obj) -> bool:
    """True for a :class:`Generator` or any object with callable ``reset``, ``apply`` and ``scene``."""
    return isinstance(obj, Generator) or all(callable(getattr(obj, m, None)) for m in ("reset", "apply", "scene"))


def build_plugin(name: str, *, assets, checkpoint_dir: str, category: str):
    """Resolve ``name`` and call its factory with the keyword arguments it accepts.

    Returns:
        the generator the factory built.

    Raises:
        PluginError: the name does not resolve, the factory raises, or it returns no Generator.
    """
    factory = resolve_factory(name)
    offered = {"assets": assets, "checkpoint_dir": str(checkpoint_dir), "category": category}
    try:
        params = inspect.signature(factory).parameters.values()
        if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
            kwargs = offered
        else:
            names = {p.name for p in params if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)}
            kwargs = {k: v for k, v in offered.items() if k in names}
    except (TypeError, ValueError):  # no signature (some builtins): offer everything
        kwargs = offered
    try:
        gen = factory(**kwargs)
    except Exception as e:  # noqa: BLE001 - the plug-in's own failure, named
        raise PluginError(f"method {name!r}: its factory raised {type(e).__name__}: {e}") from e
    if not is_generator(gen):
        missing = [m for m in ("reset", "apply", "scene") if not callable(getattr(gen, m, None))]
        raise PluginError(f"method {name!r}: its factory returned a {type(gen).__name__}, not a Generator "
                          f"(no callable {', '.join(missing)}; subclass inc3d.methods.Generator)")
    return gen
