"""Compiling the NLP's functions (``ems.optimal.split_problem``, ``NlpOptions.jit``) into one C shared library, in
the background, in a temporary folder of the problem's own, so that nothing is written into the working folder.

The functions IPOPT calls (``JIT_FUNCTIONS``) and the problem's own (the solver's oracle, by which casadi finds
them in a library) are written by one ``casadi.CodeGenerator`` into one source file and compiled by the C
compiler in a child process that runs while the caller does other work (``ems.optimal.nlp`` solves the DP
meanwhile); ``CompiledNlp.wait`` returns the library, which ``casadi.nlpsol`` then loads in place of the
symbolic problem. One file and one compiler run rather than casadi's per-function jit: the six functions
share their sparsity patterns and helpers, and the compile overlaps the DP instead of delaying it.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import tempfile

import casadi as ca

# the functions IPOPT's interface builds from the problem and calls
JIT_FUNCTIONS = ("nlp_f", "nlp_g", "nlp_grad", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")
FLAGS = ("-O1", "-fPIC", "-shared")   # -O1: most of -O2's speed of the generated code at half its compile time


def compiler() -> str | None:
    """The C compiler found on the path (gcc, else cc), or None."""
    return shutil.which("gcc") or shutil.which("cc")


def compiler_available() -> bool:
    return compiler() is not None


class CompiledNlp:
    """The problem functions of the symbolic ``nlpsol`` ``solver`` as C, compiled in the background."""

    def __init__(self, solver, name: str):
        self.folder = tempfile.TemporaryDirectory(prefix="ems-nlp-jit-", ignore_cleanup_errors=True)
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        gen.add(solver.oracle())
        for fname in JIT_FUNCTIONS:
            gen.add(solver.get_function(fname))
        source = gen.generate(self.folder.name + os.sep)
        self.library = os.path.join(self.folder.name, f"{name}.so")
        # a session of its own, so that ``cleanup`` can stop the compiler's own children with it
        self._process = subprocess.Popen([compiler(), *FLAGS, "-o", self.library, source], stdout=subprocess.PIPE,
                                         stderr=subprocess.PIPE, text=True, start_new_session=True)

    def wait(self) -> str:
        """The compiled library's path, once the compiler is done; its failure is a RuntimeError with its message."""
        _, err = self._process.communicate()
        if self._process.returncode != 0:
            raise RuntimeError(f"compiling the NLP's functions failed ({self._process.returncode}): {err.strip()}")
        return self.library

    def cleanup(self):
        """Stop the compiler if it still runs and remove the folder."""
        if self._process.poll() is None:
            os.killpg(self._process.pid, signal.SIGKILL)
            self._process.communicate()
        self.folder.cleanup()
