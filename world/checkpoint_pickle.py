"""The restricted unpickler of world checkpoints: a world pickle may name only what a world is
made of (classes and functions of pega.world and of the firmware's interface, pymunk's classes,
and a few numpy and standard-library globals), so a forged pickle cannot name ``os.system`` or
the like. Pure: bytes in, objects out."""

from __future__ import annotations

import io
import pickle

#: Globals a world pickle may name beyond its own classes (numpy's generator and arrays).
_NUMPY_GLOBALS = frozenset({
    ("numpy", "dtype"), ("numpy", "ndarray"), ("numpy._core.numeric", "_frombuffer"),
    ("numpy._core.multiarray", "_reconstruct"), ("numpy._core.multiarray", "scalar"),
    ("numpy.random._pcg64", "PCG64"), ("numpy.random._pickle", "__bit_generator_ctor"),
    ("numpy.random._pickle", "__generator_ctor"), ("numpy.random.bit_generator", "SeedSequence"),
    ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"), ("copyreg", "_reconstructor"),
    ("collections", "deque"), ("builtins", "set"), ("builtins", "frozenset"), ("builtins", "object"),
})


class _WorldUnpickler(pickle.Unpickler):
    """Resolves only what a world is made of: classes and functions defined in pega.world or in
    the firmware's interface, pymunk's classes, and the numpy globals above."""

    def find_class(self, module: str, name: str):
        if (module, name) in _NUMPY_GLOBALS:
            return super().find_class(module, name)
        own = module.startswith("pega.world.") or module == "pega.core.interface"
        if own or module.startswith("pymunk."):
            obj = super().find_class(module, name)
            if getattr(obj, "__module__", None) == module and (own or isinstance(obj, type)):
                return obj
        raise pickle.UnpicklingError(f"a world checkpoint may not name {module}.{name}")


def load(data: bytes):
    """The objects ``data`` pickles, resolved through ``_WorldUnpickler``; pickle's errors as raised."""
    return _WorldUnpickler(io.BytesIO(data)).load()
