"""Low-level ctypes declarations for libflame3d: finding the library, the C
structs and the prototype of every function in ``flame3d.h``.

Nothing here is public API; use the :mod:`flame3d` package instead. The
declarations mirror the header exactly (``uint32_t`` -> ``c_uint32`` and so
on); the enums of the header are pinned to 32 bits and are passed as
``c_int32``.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import glob
import os
import sys
from ctypes import (
    POINTER,
    Structure,
    c_char_p,
    c_double,
    c_float,
    c_int32,
    c_uint8,
    c_uint32,
    c_uint64,
    c_void_p,
)
from pathlib import Path
from typing import List, Optional, Tuple

__all__ = [
    "LIB",
    "LIB_PATH",
    "FlameConfig",
    "FlameCamera",
    "FlameVertex",
    "FlameStats",
    "FlameHandle",
    "HEADER_VERSION",
    "HEADER_VERSION_NUMBER",
]

#: The header version this binding was written against (FLAME_VERSION_*).
HEADER_VERSION: Tuple[int, int, int] = (0, 4, 0)
#: FLAME_VERSION_NUMBER of that header: MAJOR*10000 + MINOR*100 + PATCH.
HEADER_VERSION_NUMBER: int = HEADER_VERSION[0] * 10000 + HEADER_VERSION[1] * 100 + HEADER_VERSION[2]

#: Environment variable naming the shared library to load (a path).
ENV_LIBRARY = "FLAME3D_LIBRARY"


# ---- structs ----------------------------------------------------------------


class _FlameOpaque(Structure):
    """``struct flame``: opaque, only ever used through a pointer."""


#: ``flame_t *``
FlameHandle = POINTER(_FlameOpaque)


class FlameConfig(Structure):
    """``flame_config``. Always fill with ``flame_config_init`` first."""

    _fields_ = [
        ("struct_size", c_uint32),
        ("max_particles", c_uint32),
        ("seed", c_uint64),
        ("preset", c_char_p),
        # 0.2: flame_config_init writes the whole struct, so this layout must
        # be the header's in full (tests: test_config_struct_matches_library).
        ("scene_text", c_char_p),
        # 0.3: the host's memory hooks (flame_alloc_fn *, flame_free_fn *,
        # void *); this binding leaves them NULL (the C++ runtime's memory).
        ("mem_alloc", c_void_p),
        ("mem_free", c_void_p),
        ("mem_user", c_void_p),
    ]


class FlameCamera(Structure):
    """``flame_camera``: column-major 4x4 view and projection matrices."""

    _fields_ = [
        ("view", c_float * 16),
        ("proj", c_float * 16),
    ]


class FlameVertex(Structure):
    """``flame_vertex``: world position and linear RGB colour."""

    _fields_ = [
        ("position", c_float * 3),
        ("color", c_float * 3),
    ]


class FlameStats(Structure):
    """``flame_stats``. Set ``struct_size`` before ``flame_get_stats``."""

    _fields_ = [
        ("struct_size", c_uint32),
        ("particles", c_uint32),
        ("vortices", c_uint32),
        ("reserved0", c_uint32),
        ("steps", c_uint64),
        ("emitted", c_uint64),
        ("dropped", c_uint64),
        ("time", c_double),
    ]


# ---- finding the library -----------------------------------------------------

_PACKAGE_DIR = Path(__file__).resolve().parent
# bindings/python/flame3d -> repository root
_REPO_ROOT = _PACKAGE_DIR.parent.parent.parent

if sys.platform == "darwin":
    _PATTERNS = ["libflame3d.dylib", "libflame3d.*.dylib"]
elif sys.platform == "win32":
    _PATTERNS = ["flame3d.dll", "libflame3d.dll"]
else:
    # Prefer the unversioned development link, then the SONAME, then the rest.
    _PATTERNS = ["libflame3d.so", "libflame3d.so.0", "libflame3d.so.*"]


def _candidates_in(directory: Path) -> List[str]:
    """Library files matching the platform's patterns in directory, best first."""
    found: List[str] = []
    for pattern in _PATTERNS:
        for path in sorted(glob.glob(str(directory / pattern))):
            if path not in found:
                found.append(path)
    return found


def _load() -> Tuple[ctypes.CDLL, str]:
    """Load libflame3d, trying in order:

    1. ``$FLAME3D_LIBRARY`` (when set, it is the only candidate: a wrong
       explicit path is an error rather than a silent fall-back to another
       build);
    2. ``libflame3d.so*`` next to this package;
    3. the build trees of the repository: ``build/`` then ``build-test/``;
    4. the system: ``ctypes.util.find_library("flame3d")``, then
       ``libflame3d.so.0`` through the dynamic loader's search path.

    Raises ImportError listing every path tried and why each failed.
    """
    tried: List[str] = []

    def attempt(path: str) -> Optional[ctypes.CDLL]:
        try:
            return ctypes.CDLL(path)
        except OSError as exc:
            tried.append(f"  {path}: {exc}")
            return None

    explicit = os.environ.get(ENV_LIBRARY)
    if explicit:
        lib = attempt(explicit)
        if lib is not None:
            return lib, explicit
        raise ImportError(
            f"flame3d: could not load the library named by ${ENV_LIBRARY}:\n"
            + "\n".join(tried)
            + f"\nUnset {ENV_LIBRARY} to search the default locations."
        )

    candidates: List[str] = []
    for directory in (_PACKAGE_DIR, _REPO_ROOT / "build", _REPO_ROOT / "build-test"):
        found = _candidates_in(directory)
        if found:
            candidates.extend(found)
        else:
            tried.append(f"  {directory / _PATTERNS[0]}*: no such file")
    for path in candidates:
        lib = attempt(path)
        if lib is not None:
            return lib, path

    system = ctypes.util.find_library("flame3d")
    if system:
        lib = attempt(system)
        if lib is not None:
            return lib, system
    else:
        tried.append('  ctypes.util.find_library("flame3d"): not found')
    soname = {"darwin": "libflame3d.0.dylib", "win32": "flame3d.dll"}.get(sys.platform, "libflame3d.so.0")
    lib = attempt(soname)
    if lib is not None:
        return lib, soname

    raise ImportError(
        "flame3d: could not load libflame3d. Tried:\n"
        + "\n".join(tried)
        + f"\nBuild the library (cmake --build build) or set {ENV_LIBRARY} to its path."
    )


def _declare(lib: ctypes.CDLL) -> None:
    """Set argtypes and restype of every function of flame3d.h."""
    P = POINTER
    # The header's enums (flame_result, flame_param) are 32-bit ints.
    result = c_int32
    c_char_pp = P(c_char_p)
    protos = {
        # version
        "flame_version_number": (c_uint32, []),
        "flame_version_string": (c_char_p, []),
        # errors
        "flame_result_string": (c_char_p, [result]),
        "flame_last_error": (c_char_p, [FlameHandle]),
        # creation
        "flame_config_init": (None, [P(FlameConfig)]),
        "flame_create": (result, [P(FlameConfig), P(FlameHandle)]),
        "flame_destroy": (None, [FlameHandle]),
        "flame_reset": (result, [FlameHandle]),
        "flame_step": (result, [FlameHandle, c_double]),
        # presets
        "flame_preset_count": (c_int32, []),
        "flame_preset_name": (c_char_p, [c_int32]),
        # parameters
        "flame_param_count": (c_int32, []),
        "flame_param_find": (result, [c_char_p, P(c_int32)]),
        "flame_param_info": (result, [c_int32, c_char_pp, P(c_double), P(c_double), P(c_double)]),
        "flame_set_param": (result, [FlameHandle, c_int32, c_double]),
        "flame_get_param": (result, [FlameHandle, c_int32, P(c_double)]),
        # camera
        "flame_camera_look_at": (
            result,
            [P(FlameCamera), P(c_float), P(c_float), P(c_float), c_float, c_float, c_float, c_float],
        ),
        "flame_default_camera": (result, [FlameHandle, c_float, P(FlameCamera)]),
        # rendering
        "flame_render_rgba": (result, [FlameHandle, P(FlameCamera), P(c_uint8), c_int32, c_int32, c_int32]),
        "flame_build_mesh": (result, [FlameHandle, P(FlameCamera), P(FlameVertex), c_uint32, P(c_uint32)]),
        # state
        "flame_particle_count": (c_uint32, [FlameHandle]),
        "flame_get_particles": (result, [FlameHandle, P(c_float), P(c_float), c_uint32, P(c_uint32)]),
        "flame_get_stats": (result, [FlameHandle, P(FlameStats)]),
        "flame_state_hash": (result, [FlameHandle, P(c_uint64)]),
        "flame_set_effects": (result, [FlameHandle, c_uint32]),
        "flame_get_effects": (result, [FlameHandle, P(c_uint32)]),
        "flame_set_transform": (result, [FlameHandle, P(c_float)]),
        "flame_render_float": (result, [FlameHandle, P(FlameCamera), P(c_float), c_int32, c_int32, c_int32]),
        # threads (the host task callbacks are for native job systems: not bound)
        "flame_set_threads": (result, [FlameHandle, c_uint32]),
        "flame_get_threads": (result, [FlameHandle, P(c_uint32)]),
        # 0.4
        "flame_set_thread_spin": (result, [FlameHandle, c_double]),
        "flame_get_thread_spin": (result, [FlameHandle, P(c_double)]),
    }
    missing = []
    for name, (restype, argtypes) in protos.items():
        try:
            fn = getattr(lib, name)
        except AttributeError:
            missing.append(name)
            continue
        fn.restype = restype
        fn.argtypes = argtypes
    if missing:
        raise ImportError(f"flame3d: the library lacks {', '.join(missing)}; is it older than this binding?")


LIB, LIB_PATH = _load()
_declare(LIB)

_runtime = int(LIB.flame_version_number())
if _runtime // 10000 != HEADER_VERSION[0] or _runtime < HEADER_VERSION_NUMBER:
    raise ImportError(
        f"flame3d: {LIB_PATH} is version {LIB.flame_version_string().decode()}, "
        f"but this binding needs {HEADER_VERSION[0]}.x at least "
        f"{'.'.join(map(str, HEADER_VERSION))}"
    )
