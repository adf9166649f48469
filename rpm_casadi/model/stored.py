"""The model's CasADi Functions serialised in the user cache, so that a process loads them instead of
building the SX graphs again (building both modes' takes about ten times as long as loading them).

A file ``model/<key>.json`` in :func:`~rpm_casadi.io.cache_folder.cache_dir` holds one
(parameters, mode)'s Functions, each as :meth:`casadi.Function.serialize` text; the key hashes the
CasADi version, the parameters, the mode and the sources of ``description`` and ``model``, so an
edit of either, or another CasADi, builds afresh. A file that cannot be read or deserialised is
rebuilt and replaced; a cache folder that cannot be written only costs the build. The folder keeps
the :data:`KEEP` files written last.
"""

from __future__ import annotations

import functools
import hashlib
import json
import logging
import os
from collections.abc import Callable

import casadi as ca

from ..description.parameters import Parameters
from ..io.atomic import atomic_write_text
from ..io.cache_folder import cache_dir, sources_digest

__all__ = ["stored_functions", "stored_path"]

_LOG = logging.getLogger(__name__)
_FORMAT = 1
#: Files kept in the folder (the most recently written; a few hundred kB each): a sweep over many
#: designs does not fill the disk.
KEEP = 16


@functools.lru_cache(maxsize=1)
def _sources_digest() -> str:
    """Hash of the CasADi version and the sources the graphs are built from."""
    return sources_digest(f"{ca.CasadiMeta.version()}\0{_FORMAT}", ("description", "model"))


def stored_path(params: Parameters, mode: str) -> str:
    """The cache file of one (parameters, mode)'s Functions (the folder is not created)."""
    key = hashlib.sha256(f"{_sources_digest()}\0{params!r}\0{mode}".encode()).hexdigest()[:24]
    return os.path.join(cache_dir(create=False), "model", f"functions-{key}.json")


def stored_functions(params: Parameters, mode: str,
                     build: Callable[[], dict[str, ca.Function]]) -> dict[str, ca.Function]:
    """The Functions of ``build()`` for (``params``, ``mode``): loaded from the cache, else built and stored."""
    path = stored_path(params, mode)
    try:
        with open(path, encoding="utf-8") as fh:
            text = json.load(fh)
        return {name: ca.Function.deserialize(s) for name, s in text.items()}
    except FileNotFoundError:
        pass
    except Exception as exc:  # noqa: BLE001  (a truncated or foreign file: build again)
        _LOG.debug("model functions %s not loaded (%s); building them", path, exc)
    functions = build()
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        atomic_write_text(path, json.dumps({name: f.serialize() for name, f in functions.items()}))
        _prune(os.path.dirname(path))
    except OSError as exc:
        _LOG.debug("model functions not stored in %s (%s)", path, exc)
    return functions


def _prune(folder: str) -> None:
    """Keep the :data:`KEEP` most recently written function files of ``folder``."""
    files = [e for e in os.scandir(folder) if e.name.startswith("functions-") and e.name.endswith(".json")]
    files.sort(key=lambda e: e.stat().st_mtime, reverse=True)
    for e in files[KEEP:]:
        try:
            os.unlink(e.path)
        except OSError:
            pass
