"""Compile CasADi functions to C once and cache the shared library on disk.

:func:`compiled_library` writes the C code of some functions (CasADi's ``CodeGenerator``),
compiles it with the system's C compiler and keeps the ``.so`` in a cache folder, under a
name that carries a hash of everything that defines it (the caller's key — for the NMPC a
serialisation of the NLP and the backend settings —, the functions' structure, the CasADi
version and the compiler flags). A later build of the same problem finds the library
and loads it without compiling; a changed problem has another hash, so it is compiled anew.

The cache folder is the caller's, else ``$RALTPER_CACHE_DIR``, else ``~/.cache/raltper_gym``
(subfolder ``nmpc``). Without a working compiler (none found, or compiling fails) or a
writable cache folder, a ``RuntimeWarning`` says so and :func:`compiled_library` returns
None: the caller keeps its uncompiled (virtual machine) functions, which give the same
results, slower.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import casadi as ca

__all__ = ["CFLAGS", "COMPILER", "CompiledLibrary", "cache_dir", "compiled_library", "compiler"]

#: the C compiler; None: ``$CC``, else ``gcc``, else ``cc`` on the PATH (tests set a path)
COMPILER: str | None = None
#: flags of every build (part of the cache key). -O1: CasADi's advice for large generated
#: code (-O2/-O3 compile several times longer for a few per cent)
CFLAGS: tuple[str, ...] = ("-O1", "-fPIC", "-shared")


@dataclass(frozen=True)
class CompiledLibrary:
    """A shared library in the cache and how this process got it."""

    path: Path
    how: Literal["compiled", "cached"]  #: compiled by this call, or found in the cache


def cache_dir(folder: str | os.PathLike[str] | None = None) -> Path:
    """The cache folder: ``folder``, else ``$RALTPER_CACHE_DIR``, else ``~/.cache/raltper_gym``
    (each with the subfolder ``nmpc``)."""
    root = folder or os.environ.get("RALTPER_CACHE_DIR") or Path.home() / ".cache" / "raltper_gym"
    return Path(root).expanduser() / "nmpc"


def compiler() -> str | None:
    """The C compiler's path (:data:`COMPILER`, ``$CC``, ``gcc`` or ``cc``), or None."""
    if COMPILER is not None:
        return COMPILER
    for name in (os.environ.get("CC"), "gcc", "cc"):
        if name:
            found = shutil.which(name)
            if found:
                return found
    return None


def _digest(prefix: str, key: str, cc: str) -> str:
    h = hashlib.sha256()
    for part in (prefix, key, str(ca.CasadiMeta.version()), os.path.basename(cc), " ".join(CFLAGS)):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()[:20]


def _signature(fn: Any) -> str:
    """What a compiled function is, cheaply: name, sparsity of inputs and outputs, size."""
    parts = [fn.name(), str(fn.n_instructions()), str(fn.n_nodes())]
    parts += [fn.sparsity_in(i).serialize() for i in range(fn.n_in())]
    parts += [fn.sparsity_out(i).serialize() for i in range(fn.n_out())]
    return "|".join(parts)


def compiled_library(
    prefix: str,
    functions: Sequence[Any],
    key: str,
    folder: str | os.PathLike[str] | None = None,
) -> CompiledLibrary | None:
    """The shared library of ``functions`` for ``key``: from the cache, or compiled now.

    ``prefix`` names the library (``{prefix}_{hash}.so``), the hash of ``key`` (the NMPC
    passes a serialisation of its NLP and settings) and of the functions' structure (names,
    input and output sparsity, number of operations).
    Returns None, with a ``RuntimeWarning``, when no compiler works or the cache folder
    cannot be written; the caller then keeps its functions.
    """
    cc = compiler()
    if cc is None or not (os.path.isfile(cc) and os.access(cc, os.X_OK)):
        warnings.warn(
            f"NMPC codegen: no C compiler found ({cc or 'none of $CC, gcc, cc'}); using the "
            "uncompiled CasADi functions (install gcc, or set $CC, for compiled ones)",
            RuntimeWarning,
            stacklevel=3,
        )
        return None
    out = cache_dir(folder)
    # the functions' structure is part of the key (names, input and output sparsity, the
    # number of operations), so that a change in what is compiled from the same NLP (an
    # output made dense, another Hessian) never loads a library built for the old functions
    whole = "\n".join([key, *(_signature(fn) for fn in functions)])
    lib = out / f"{prefix}_{_digest(prefix, whole, cc)}.so"
    if lib.is_file():
        return CompiledLibrary(lib, "cached")
    try:
        out.mkdir(parents=True, exist_ok=True)
        writable = os.access(out, os.W_OK)
    except OSError as err:
        writable, reason = False, str(err)
    else:
        reason = "not writable"
    if not writable:
        warnings.warn(
            f"NMPC codegen: cannot write the cache folder {out} ({reason}); using the "
            "uncompiled CasADi functions (set NMPCConfig.codegen_dir or $RALTPER_CACHE_DIR "
            "to a writable folder for compiled ones)",
            RuntimeWarning,
            stacklevel=3,
        )
        return None
    with tempfile.TemporaryDirectory(prefix="raltper_codegen_") as tmp:
        name = f"{prefix}.c"
        gen = ca.CodeGenerator(name, {"with_header": False})
        for fn in functions:
            gen.add(fn)
        gen.generate(tmp + os.sep)
        part = Path(tmp) / f"{prefix}.so"
        cmd = [cc, *CFLAGS, os.path.join(tmp, name), "-o", str(part), "-lm"]
        try:
            subprocess.run(cmd, check=True, capture_output=True, text=True)
        except (OSError, subprocess.CalledProcessError) as err:
            detail = getattr(err, "stderr", "") or str(err)
            warnings.warn(
                f"NMPC codegen: compiling with {cc} failed ({detail.strip()[:300]}); using the "
                "uncompiled CasADi functions",
                RuntimeWarning,
                stacklevel=3,
            )
            return None
        # atomic: a concurrent build of the same problem finds a whole library or none
        staged = out / f".{lib.name}.{os.getpid()}.tmp"
        shutil.copyfile(part, staged)
        os.replace(staged, lib)
    return CompiledLibrary(lib, "compiled")
