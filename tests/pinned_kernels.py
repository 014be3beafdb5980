"""Call a function in a fresh interpreter whose CPU-dependent numeric kernels are pinned, so that a baseline
made on one x86-64 machine holds to the last bit on another.

numpy chooses its float64 loops for sin, cos, exp and the like by the CPU's SIMD level (an AVX-512 machine
takes other code than an AVX2 one, with other last bits) and OpenBLAS its matrix kernels by the CPU model;
a closed-loop MPC run carries a last-bit difference on to micrometres (seen: 6.0e-6 m on
klaf_mpc_crosswind_obstacles between an AVX-512 Intel Xeon and an AVX2 AMD EPYC, the same tree). Pinned
here: numpy's dispatch at most X86_V3 (AVX2), OpenBLAS's Haswell kernels, one BLAS thread. Both variables
must be set before numpy loads, hence the fresh interpreter.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PINNED = {
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",
    "OPENBLAS_CORETYPE": "Haswell",
    "OPENBLAS_NUM_THREADS": "1",
}
_CALL = """
import pickle, sys
sys.path[:0] = [{root!r}, {folder!r}]
import importlib
function = getattr(importlib.import_module({module!r}), {name!r})
with open({args!r}, "rb") as fh:
    args = pickle.load(fh)
with open({out!r}, "wb") as fh:
    pickle.dump(function(*args), fh)
"""


def call_pinned(module_file: str, name: str, *args):
    """module_file's function `name` called with args (picklable) in a pinned interpreter; its result."""
    module = Path(module_file)
    with tempfile.TemporaryDirectory() as tmp:
        arg_file, out_file = Path(tmp) / "args.pickle", Path(tmp) / "out.pickle"
        arg_file.write_bytes(pickle.dumps(args))
        code = _CALL.format(root=str(ROOT), folder=str(module.parent), module=module.stem, name=name,
                            args=str(arg_file), out=str(out_file))
        done = subprocess.run([sys.executable, "-c", code], env={**os.environ, **PINNED}, capture_output=True,
                              text=True)
        if done.returncode != 0:
            raise RuntimeError(f"{module.name}:{name} failed in the pinned interpreter:\n{done.stderr}")
        return pickle.loads(out_file.read_bytes())
