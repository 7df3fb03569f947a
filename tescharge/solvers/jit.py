"""Compiled NLP functions: what Ipopt evaluates every iteration (the objective, the constraints and their
derivatives), generated as C by CasADi, compiled once and kept in the cache folder.

The shaping NLP stays an MX graph (the coil limit's compact forms, CasADi's B-spline node and the active-cell
polynomial, have no SX form), whose derivative functions the virtual machine interprets node by node; most of an
iteration's time goes there (``benchmarks/bench_nlp_lessons.py``). Where the functions compile, the shaping NLP
embeds the active-cell form (:attr:`tescharge.formulation.profiles.Submodels.embedded_coil_fn`).
:class:`CompiledFunctions` generates the C code of
:data:`JIT_FUNCTIONS` from a built ``nlpsol``, keys it by the SHA-256 of that code, the compiler, its flags,
CasADi's version and the machine, and loads ``<cache>/nlp_jit/<digest>.so`` with ``casadi.external`` when it
is there. When it is not, the compiler runs **in the background** (a child process that writes the library
and renames it into place, under a lock file so that parallel workers compile it once) and the solver keeps
the interpreted functions until the library is ready: the first solves of a new problem never wait for the
compiler (seconds), later ones and every later process use the binary. No compiler, a failed compile or a
library that does not load give the interpreted functions, with one warning.

``TESCHARGE_JIT``: ``auto`` (default: as above), ``wait`` (compile and wait on a cache miss: what the speed
study uses, so that its figures are the compiled functions'), ``off`` (never). ``TESCHARGE_JIT_FLAGS``
overrides :data:`JIT_FLAGS`; ``CC`` the compiler.
"""
from __future__ import annotations

import hashlib
import logging
import os
import platform
import shlex
import subprocess
import time
from pathlib import Path

from ..toolchain import compiler

log = logging.getLogger("tescharge.solvers.jit")

JIT_FUNCTIONS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")
"""The nlpsol functions compiled. The derivatives replace the Ipopt interface's own (:data:`OPTION_OF`); the
objective and the constraints become the compiled solver's NLP itself (:data:`ORACLE_OF`: ``f`` and ``g`` are calls
of the compiled ``nlp_f`` and ``nlp_g``, whose reverse derivatives :data:`ADJOINTS` are compiled beside them because
CasADi derives the final multiplier function ``nlp_grad`` from them). The compiled evaluations give the same
iterates as the interpreted ones (``tests/test_solver_speedups.py`` checks the answers bit for bit)."""
OPTION_OF = {"nlp_grad_f": "grad_f", "nlp_jac_g": "jac_g", "nlp_hess_l": "hess_lag"}
ORACLE_OF = {"nlp_f": "f", "nlp_g": "g"}
ADJOINTS = ("nlp_f", "nlp_g")
"""The functions whose first reverse derivative (``adj1_<name>``, the name CasADi's ``external`` looks for) is
compiled too."""
JIT_FLAGS = ("-O1",)
"""Compiler flags: higher optimisation levels compile for longer and gain little on this code
(``experiments/solver_speed.py`` measures the solves)."""
STALE_LOCK_S = 180.0
"""A lock file older than this [s] is taken for a compile that died (a compile takes seconds)."""
KEEP_LIBRARIES = 64
"""At most this many compiled libraries are kept (the oldest are removed)."""

_warned: set = set()


def jit_folder() -> Path:
    """``<cache>/nlp_jit`` (the cache folder: ``$TESCHARGE_CACHE_DIR`` or ``~/.cache/tescharge``)."""
    return Path(os.environ.get("TESCHARGE_CACHE_DIR", Path.home() / ".cache" / "tescharge")) / "nlp_jit"


def flags() -> tuple[str, ...]:
    env = os.environ.get("TESCHARGE_JIT_FLAGS")
    return tuple(shlex.split(env)) if env else JIT_FLAGS


def _warn_once(key: str, msg: str, *args) -> None:
    if key not in _warned:
        _warned.add(key)
        log.warning(msg, *args)


class CompiledFunctions:
    """The compiled :data:`JIT_FUNCTIONS` of one ``nlpsol`` Function.

    Parameters
    ----------
    solver : casadi.Function
        A built (interpreted) ``nlpsol``: its :data:`JIT_FUNCTIONS` are compiled.
    nlp : dict
        Its NLP (``x, p, f, g``): what the cache key digests.
    wait : bool
        On a cache miss, compile now and wait (else in the background).

    Attributes
    ----------
    state : {"ready", "compiling", "failed", "off"}
    digest : str
    path : Path
        The shared library.
    compile_s : float
        Seconds the compile took (this process's, when it waited or polled it to the end).
    """

    def __init__(self, solver, nlp: dict, *, wait: bool = False):
        import casadi as ca

        self.state, self.functions, self.oracle, self.proc, self.compile_s = "off", None, None, None, float("nan")
        self.codegen_s = float("nan")
        self._solver = solver
        cc = compiler()
        if cc is None:
            _warn_once("no-compiler", "no C compiler found (gcc, cc, clang or $CC): the NLP functions are "
                       "interpreted, not compiled")
            self.state = "failed"
            return
        # the key: the NLP itself (CasADi's serialisation of its graph, constants included) and everything that
        # turns it into machine code, so a cache hit needs no code generation
        oracle = ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]], ["x", "p"], ["f", "g"])
        key = "\0".join([oracle.serialize(), ",".join(JIT_FUNCTIONS), cc, " ".join(flags()), ca.__version__,
                         platform.machine(), platform.system()])
        self.digest = hashlib.sha256(key.encode()).hexdigest()[:24]
        folder = jit_folder()
        self.path = folder / f"{self.digest}.so"
        self.cc = cc
        if self.path.exists() and self._load():
            return
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            _warn_once("folder", "the compiled NLP functions cannot be kept in %s (%s): interpreted", folder, exc)
            self.state = "failed"
            return
        self._start(wait=wait)

    def _code(self) -> str | None:
        import casadi as ca

        t = time.perf_counter()
        try:
            gen = ca.CodeGenerator("tescharge_nlp.c", {"with_header": False})
            for name in JIT_FUNCTIONS:
                gen.add(self._solver.get_function(name))
            for name in ADJOINTS:
                gen.add(self._solver.get_function(name).reverse(1))
            code = gen.dump()
        except Exception as exc:  # noqa: BLE001 - a function without C code: stay interpreted
            _warn_once(f"codegen-{type(exc).__name__}", "the NLP functions could not be generated as C (%s): "
                       "interpreted", exc)
            return None
        self.codegen_s = time.perf_counter() - t
        return code

    # ------------------------------------------------------------------ compile
    def _start(self, *, wait: bool) -> None:
        folder = self.path.parent
        lock = folder / f"{self.digest}.lock"
        if not self._take_lock(lock):
            self.state = "compiling"  # another process compiles it; poll() finds the library when it is there
            self._lock_of_other = lock
            self.proc = None
            if wait:
                self.wait()
            return
        code = self._code()
        if code is None:
            lock.unlink(missing_ok=True)
            self.state = "failed"
            return
        tag = f"{self.digest}.{os.getpid()}"
        src, tmp = folder / f"{tag}.c", folder / f"{tag}.so.tmp"
        try:
            src.write_text(code)
        except OSError as exc:
            lock.unlink(missing_ok=True)
            _warn_once("write", "the NLP functions' C code could not be written (%s): interpreted", exc)
            self.state = "failed"
            return
        cmd = [*shlex.split(self.cc), *flags(), "-shared", "-fPIC", "-o", str(tmp), str(src)]
        self._t_start = time.perf_counter()
        self._files = (src, tmp, lock)
        if wait or os.name != "posix":
            res = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            ok = res.returncode == 0 and tmp.exists()
            if ok:
                os.replace(tmp, self.path)
            self._cleanup()
            self.compile_s = time.perf_counter() - self._t_start
            if not ok:
                self._failed(res.stderr)
                return
            self._prune()
            self._load()
            return
        # in the background: the child renames the library into place itself, so it lands in the cache even when
        # this process ends first
        script = ('"$@" 2> "$TC_LOG" && mv -f "$TC_TMP" "$TC_OUT"; status=$?; rm -f "$TC_SRC" "$TC_TMP" "$TC_LOCK"; '
                  '[ $status -eq 0 ] && rm -f "$TC_LOG"; exit $status')
        self._log = folder / f"{tag}.log"
        env = {**os.environ, "TC_TMP": str(tmp), "TC_OUT": str(self.path), "TC_SRC": str(src), "TC_LOCK": str(lock),
               "TC_LOG": str(self._log)}
        try:
            self.proc = subprocess.Popen(["sh", "-c", script, "sh", *cmd], stdin=subprocess.DEVNULL,
                                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        except OSError as exc:
            self._cleanup()
            self._failed(str(exc))
            return
        self.state = "compiling"

    @staticmethod
    def _take_lock(lock: Path) -> bool:
        for _ in range(2):
            try:
                fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                try:
                    if time.time() - lock.stat().st_mtime > STALE_LOCK_S:
                        lock.unlink(missing_ok=True)
                        continue
                except OSError:
                    continue
                return False
            except OSError:
                return False
            with os.fdopen(fd, "w") as f:
                f.write(f"{os.getpid()}\n")
            return True
        return False

    def _cleanup(self) -> None:
        for f in getattr(self, "_files", ()):
            try:
                Path(f).unlink(missing_ok=True)
            except OSError:
                pass

    def _failed(self, why: str) -> None:
        self.state = "failed"
        _warn_once(f"compile-{self.digest}", "compiling the NLP functions failed (%s): interpreted",
                   (why or "").strip()[-300:])

    def _prune(self) -> None:
        try:
            libs = sorted(self.path.parent.glob("*.so"), key=lambda f: f.stat().st_mtime)
            for f in libs[:-KEEP_LIBRARIES]:
                f.unlink(missing_ok=True)
        except OSError:
            pass

    def _load(self) -> bool:
        import casadi as ca

        try:
            self.functions = {OPTION_OF[n]: ca.external(n, str(self.path)) for n in OPTION_OF}
            self.oracle = {ORACLE_OF[n]: ca.external(n, str(self.path)) for n in ORACLE_OF}
        except Exception as exc:  # noqa: BLE001 - a broken library: remove it, stay interpreted
            _warn_once(f"load-{self.digest}", "the compiled NLP functions %s did not load (%s): interpreted",
                       self.path, exc)
            try:
                self.path.unlink(missing_ok=True)
            except OSError:
                pass
            self.state, self.functions, self.oracle = "failed", None, None
            return False
        self.state = "ready"
        try:
            os.utime(self.path)  # recently used: kept by the pruning
        except OSError:
            pass
        return True

    # ------------------------------------------------------------------ use
    def nlp(self, nlp: dict) -> dict:
        """The NLP ``nlp`` (``x, p``) with its objective and constraints the compiled ``nlp_f`` and ``nlp_g``."""
        import casadi as ca

        x, p = (ca.MX.sym(k, nlp[k].sparsity()) for k in ("x", "p"))
        return {"x": x, "p": p, **{k: f(x, p) for k, f in self.oracle.items()}}

    def poll(self) -> dict | None:
        """The compiled derivative functions (``{"grad_f", "jac_g", "hess_lag"}`` -> casadi.Function) once ready,
        else None (the compiled objective and constraints: :meth:`nlp`)."""
        if self.state == "ready":
            return self.functions
        if self.state != "compiling":
            return None
        if self.proc is not None:
            code = self.proc.poll()
            if code is None:
                return None
            self.proc = None
            err = ""
            log_file = getattr(self, "_log", None)
            if log_file is not None and log_file.exists():
                try:
                    err = log_file.read_text()
                    log_file.unlink()
                except OSError:
                    pass
            self.compile_s = time.perf_counter() - self._t_start
            if code != 0 or not self.path.exists():
                self._failed(err)
                return None
            self._prune()
            return self.functions if self._load() else None
        # compiled by another process
        if self.path.exists():
            return self.functions if self._load() else None
        lock = getattr(self, "_lock_of_other", None)
        if lock is not None and not lock.exists() and not self.path.exists():
            self.state = "failed"  # the other process's compile failed or died
        return None

    def wait(self, timeout_s: float = 120.0) -> dict | None:
        """Wait (at most ``timeout_s``) for a background compile; the functions, or None."""
        t = time.perf_counter()
        while self.state == "compiling" and time.perf_counter() - t < timeout_s:
            if self.proc is not None:
                try:
                    self.proc.wait(timeout=max(0.0, timeout_s - (time.perf_counter() - t)))
                except subprocess.TimeoutExpired:
                    break
            out = self.poll()
            if out is not None or self.state != "compiling":
                return out
            time.sleep(0.05)
        return self.poll()
