"""Where the package keeps what it computes once for every process: the user cache folder.

``RPM_CASADI_CACHE``, else ``$XDG_CACHE_HOME/rpm-casadi`` or ``~/.cache/rpm-casadi``. The
compiled libraries (:mod:`rpm_casadi.codegen.cache`) and the serialised model Functions
(:mod:`rpm_casadi.model.stored`) live there.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Sequence

__all__ = ["cache_dir", "sources_digest"]


def cache_dir(create: bool = True) -> str:
    """The cache folder for compiled libraries (created if missing; OSError if it cannot be)."""
    d = os.environ.get("RPM_CASADI_CACHE")
    if not d:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        d = os.path.join(base, "rpm-casadi")
    if create:
        os.makedirs(d, exist_ok=True)
    return d


def sources_digest(salt: str, subpackages: Sequence[str]) -> str:
    """SHA-256 (hex) of ``salt`` and the ``.py`` sources of the package's ``subpackages``: a cache key part
    that changes with any edit of the code a cached result is computed by."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    h = hashlib.sha256(salt.encode())
    for sub in subpackages:
        folder = os.path.join(root, sub)
        for name in sorted(os.listdir(folder)):
            if name.endswith(".py"):
                with open(os.path.join(folder, name), "rb") as fh:
                    h.update(name.encode() + b"\0" + fh.read())
    return h.hexdigest()
