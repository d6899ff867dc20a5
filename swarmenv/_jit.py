"""Numba compile options shared by the compiled kernels."""

from __future__ import annotations

import numba

__all__ = ["NO_NRT"]

NO_NRT = {"_nrt": False} if hasattr(numba.core.cpu.CPUTargetOptions, "_nrt") else {}
"""Numba's switch for compiling a kernel without its runtime, for kernels that allocate
nothing (their caller passes them their scratch space). Without the runtime a kernel stops
counting references to every array it handles: a tax of about 100 ns a robot or a row, more
than the work, in kernels that loop over robots. The option is numba's own (private); where a
numba lacks it, kernels compile with the runtime, and run the same, slower."""
