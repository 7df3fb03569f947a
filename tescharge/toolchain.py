"""The C compiler and the ``TESCHARGE_JIT`` switch: whether the shaping NLP's functions are compiled.

Two layers read it: :mod:`tescharge.solvers.jit`, which compiles the functions, and the formulation, whose
shaping NLP embeds the coil-limit form that is fastest the way its functions will be evaluated
(:attr:`tescharge.formulation.profiles.Submodels.embedded_coil_fn`).
"""
from __future__ import annotations

import os
import shlex
import shutil

JIT_MODES = ("auto", "wait", "off")
"""Values of ``TESCHARGE_JIT``: ``auto`` compiles in the background, ``wait`` compiles and waits, ``off`` never."""


def jit_mode() -> str:
    """``TESCHARGE_JIT`` (``auto`` unless set to ``wait`` or ``off``)."""
    mode = os.environ.get("TESCHARGE_JIT", "auto").strip().lower() or "auto"
    return mode if mode in JIT_MODES else "auto"


def compiler() -> str | None:
    """The C compiler: ``$CC``, else gcc, cc or clang on the PATH; None when there is none."""
    cc = os.environ.get("CC")
    if cc and shutil.which(shlex.split(cc)[0]):
        return cc
    for name in ("gcc", "cc", "clang"):
        if shutil.which(name):
            return name
    return None


def compiles() -> bool:
    """Whether NLP functions will be compiled: a C compiler is found and ``TESCHARGE_JIT`` is not ``off``."""
    return jit_mode() != "off" and compiler() is not None
