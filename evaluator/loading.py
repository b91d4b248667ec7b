"""Finding an agent from what the user typed: ``my_agent``, ``path/to/agent.py``, ``pkg.module[:Name]``, or
a name registered under the ``shopvrb2.agents`` entry point (``oracle``, ``random``, and any package's).

Inside a file or module the agent is the attribute named after ``:``, else ``Agent`` or ``make_agent``,
else the one class defined there with ``reset`` and ``act``. A class is instantiated without arguments.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Callable
from importlib.metadata import entry_points
from pathlib import Path

from shopvrb2.errors import InvalidInputError
from shopvrb2.registry import did_you_mean

ENTRY_POINT_GROUP = "shopvrb2.agents"


class AgentLoadError(InvalidInputError):
    """The agent named on the command line cannot be found or imported."""


def registered_agents() -> dict[str, object]:
    """Entry points of the ``shopvrb2.agents`` group by name."""
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def check_agent_exists(spec: str) -> None:
    """Raise :class:`AgentLoadError` (with a did-you-mean) when ``spec`` names no registered agent, no file and
    no importable top-level module; never runs the agent's code, so it may run outside the sandbox (which
    hides the folders above the dataset from a confined process, and with them what a did-you-mean needs)."""
    registered = registered_agents()
    if spec in registered:
        return
    name, _, _ = spec.partition(":")
    path = Path(name if name.endswith(".py") else f"{name}.py")
    if path.is_file():
        return
    if name.endswith(".py"):
        raise AgentLoadError(f"agent {spec!r}: no such file {path}.{did_you_mean(str(path), _python_files(path.parent))}")
    if importlib.util.find_spec(name.split(".")[0]) is None:
        raise AgentLoadError(_no_module(spec, name, path, registered))


def _no_module(spec: str, name: str, path: Path, registered: dict[str, object]) -> str:
    known = ", ".join(sorted(registered)) or "none"
    hint = did_you_mean(name, [*registered, *(p.removesuffix(".py") for p in _python_files(path.parent))])
    return f"agent {spec!r}: no file {path} here, no module {name}, and no registered agent of that name (registered: {known}).{hint}"


def load_agent_factory(spec: str) -> Callable[[], object]:
    """A zero-argument callable that makes a fresh agent for ``spec`` (see the module docstring)."""
    registered = registered_agents()
    if spec in registered:
        return _factory(registered[spec].load(), spec)
    name, _, attr = spec.partition(":")
    path = Path(name if name.endswith(".py") else f"{name}.py")
    if path.is_file():
        return _factory(_pick(_import_file(path, spec), attr, spec), spec)
    check_agent_exists(spec)
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name and name.startswith(exc.name):
            raise AgentLoadError(_no_module(spec, name, path, registered)) from None
        raise AgentLoadError(f"agent {spec!r} failed to import: {exc}") from None
    except Exception as exc:
        raise AgentLoadError(f"agent {spec!r} failed to import: {type(exc).__name__}: {exc}") from None
    return _factory(_pick(module, attr, spec), spec)


def _python_files(folder: Path) -> list[str]:
    """The ``.py`` files of ``folder`` as they would be typed (``agents/clier.py``), for a did-you-mean."""
    prefix = "" if folder == Path(".") else f"{folder}/"
    return sorted(f"{prefix}{p.name}" for p in folder.glob("*.py")) if folder.is_dir() else []


def resolve_spec(spec: str) -> str:
    """``spec`` with a file agent's path made absolute, so it loads the same from any working directory
    (a child process, a Ray worker)."""
    if spec in registered_agents():
        return spec
    name, sep, attr = spec.partition(":")
    path = Path(name if name.endswith(".py") else f"{name}.py")
    return f"{path.resolve()}{sep}{attr}" if path.is_file() else spec


def _import_file(path: Path, spec: str):
    module_name = f"shopvrb2_agent_{path.stem}"
    loader_spec = importlib.util.spec_from_file_location(module_name, path.resolve())
    module = importlib.util.module_from_spec(loader_spec)
    sys.modules[module_name] = module  # so pickling and dataclasses inside it work
    try:
        loader_spec.loader.exec_module(module)
    except Exception as exc:
        raise AgentLoadError(f"agent {spec!r} failed to import: {type(exc).__name__}: {exc}") from None
    return module


def _pick(module, attr: str, spec: str):
    if attr:
        if not hasattr(module, attr):
            raise AgentLoadError(f"agent {spec!r}: {module.__name__} has no attribute {attr!r}")
        return getattr(module, attr)
    for name in ("Agent", "make_agent"):
        if hasattr(module, name):
            return getattr(module, name)
    classes = [v for v in vars(module).values() if isinstance(v, type) and v.__module__ == module.__name__
               and callable(getattr(v, "act", None)) and callable(getattr(v, "reset", None))]
    if len(classes) != 1:
        found = ", ".join(c.__name__ for c in classes) or "none"
        raise AgentLoadError(f"agent {spec!r}: expected one class with reset() and act() (or a class named Agent), "
                             f"found {found}")
    return classes[0]


def _factory(target, spec: str) -> Callable[[], object]:
    if not callable(target):
        raise AgentLoadError(f"agent {spec!r} is not a class or a function that makes an agent")
    if not isinstance(target, type) and callable(getattr(target, "act", None)):
        return lambda: target  # an agent instance
    return target
