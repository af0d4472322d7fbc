"""Compile batch kernels into the on-disk cache in a separate interpreter.

``python -m ohmdrive.sim._warm`` reads a pickled list of ``(structure, kernel arguments)``
calls from standard input and runs each (:func:`ohmdrive.sim.compose.compile_call`):
:func:`ohmdrive.sim.compose.warm` starts several, one per CPU it is given.
"""

from __future__ import annotations

import pickle
import sys

from ohmdrive.sim.compose import compile_call


def main() -> None:
    """Run the calls read from standard input."""
    for call in pickle.loads(sys.stdin.buffer.read()):
        compile_call(call)


if __name__ == "__main__":
    main()
