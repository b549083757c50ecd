"""Compiling the CasADi functions IPOPT calls into C shared libraries (``ems.optimal.nlp``, ``NlpOptions.jit``),
each in a temporary folder of its own problem, so that nothing is written into the working folder."""
from __future__ import annotations

import os
import shutil
import tempfile

# the functions IPOPT's interface builds from the problem and calls; compiled one by one when ``jit``
JIT_FUNCTIONS = ("nlp_f", "nlp_g", "nlp_grad", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")


def compiler_available() -> bool:
    return shutil.which("gcc") is not None or shutil.which("cc") is not None


def compiled_functions(jit_name):
    """``nlpsol``'s "specific_options" that compile every function of ``JIT_FUNCTIONS``, and the temporary
    folder that holds their sources and libraries (to clean up when the solver is released).

    Not the solver's own "jit" option: casadi writes that one's source into the working folder, whatever
    "directory" says. Each function IPOPT calls is compiled on its own (casadi's per-function jit, through
    the factory's "final_options"), which honours the folder. casadi cleans nothing up (it would warn if
    the folder went first); the folder goes when its owner cleans it up or is collected."""
    folder = tempfile.TemporaryDirectory(prefix="ems-nlp-jit-", ignore_cleanup_errors=True)
    compiled = {"jit": True, "compiler": "shell", "jit_cleanup": False, "jit_name": jit_name,
                "jit_temp_suffix": True,
                "jit_options": {"flags": ["-O1"], "verbose": False, "cleanup": False,
                                "directory": folder.name + os.sep}}
    return {name: {"final_options": compiled} for name in JIT_FUNCTIONS}, folder
