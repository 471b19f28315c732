"""flame3d: 3D flames from a vortex field and particles (Takakura et al. 1994).

A ctypes binding of libflame3d's C API (``flame3d.h``); standard library only,
numpy optional. Example::

    import flame3d

    with flame3d.Flame(preset="candle", seed=1) as f:
        f.params["buoyancy.k"] = 2.0
        for _ in range(48):
            f.step(1 / 24)
        image = f.render(512, 512)          # numpy (512, 512, 4) uint8, or bytearray
        f.save_png("candle.png", 512, 512)

Every failure of the library raises :class:`FlameError` (or one of its
subclasses, which are also the matching built-in exception: an unknown name is
a :class:`KeyError`, a bad value a :class:`ValueError`), carrying the
library's result code, its name and its message.

The library is found through ``$FLAME3D_LIBRARY``, then next to this package,
then the repository's ``build/`` and ``build-test/``, then the system; see
:mod:`flame3d._lib`. Set ``FLAME3D_NO_NUMPY=1`` (or call
``flame3d.use_numpy(False)``) to get plain Python containers even when numpy
is installed.
"""

from __future__ import annotations

import difflib
import enum
import numbers
import os
import threading
import weakref
from collections import namedtuple
from collections.abc import MutableMapping
from ctypes import POINTER, byref, c_char_p, c_double, c_float, c_int32, c_uint8, c_uint32, c_uint64, sizeof
from dataclasses import dataclass
from typing import Any, Iterator, List, Optional, Sequence, Tuple, Union

from . import _lib
from ._lib import LIB as _L
from ._lib import FlameCamera as _CCamera
from ._lib import FlameConfig as _CConfig
from ._lib import FlameHandle as _CHandle
from ._lib import FlameStats as _CStats
from ._lib import FlameVertex as _CVertex
from ._png import encode_png, read_png, write_png

try:  # numpy is optional; _np is the one reference every function consults.
    if os.environ.get("FLAME3D_NO_NUMPY"):
        raise ImportError("disabled by FLAME3D_NO_NUMPY")
    import numpy as _numpy_module
except ImportError:
    _numpy_module = None
_np: Any = _numpy_module

__all__ = [
    "Flame",
    "EFFECT_RANDOM_VORTICES",
    "EFFECT_FIXED_VORTICES",
    "EFFECT_INTERACTION",
    "EFFECT_BUOYANCY",
    "EFFECT_WIND",
    "EFFECT_VORTEX_DRIFT",
    "EFFECT_TEMPERATURE_FADE",
    "EFFECT_ALL",
    "Camera",
    "Params",
    "ParamInfo",
    "Stats",
    "Result",
    "FlameError",
    "InvalidArgumentError",
    "OutOfMemoryError",
    "NotFoundError",
    "ParseError",
    "InternalError",
    "FlameClosedError",
    "version",
    "version_number",
    "presets",
    "param_names",
    "param_info",
    "result_string",
    "camera_look_at",
    "use_numpy",
    "encode_png",
    "write_png",
    "read_png",
    "HEADER_VERSION",
    "LIBRARY_PATH",
]

#: Version of the header this binding mirrors, as (major, minor, patch).
HEADER_VERSION: Tuple[int, int, int] = _lib.HEADER_VERSION
#: Path (or name) of the shared library that was loaded.
LIBRARY_PATH: str = _lib.LIB_PATH
#: The binding's own version: the header version it was written against.
__version__ = ".".join(map(str, HEADER_VERSION))

# Limits of flame_render_rgba, checked here before a buffer is allocated.
_MAX_SIDE = 65536
_MAX_PIXELS = 1 << 28

Vec3 = Sequence[float]


def use_numpy(enabled: Optional[bool] = None) -> bool:
    """Query or choose whether results are numpy arrays.

    With no argument, return whether numpy is in use. ``use_numpy(False)``
    makes every call return plain Python containers (``bytearray``, lists);
    ``use_numpy(True)`` switches back and raises ImportError when numpy is
    not installed. Returns the new state.
    """
    global _np
    if enabled is not None:
        if enabled:
            if _numpy_module is None:
                import numpy  # noqa: F401  (raises the real ImportError)

                _np = numpy
            else:
                _np = _numpy_module
        else:
            _np = None
    return _np is not None


# ---- errors -------------------------------------------------------------------


# The effects a flame simulates (flame_effect; stable bits): Flame.effects.
EFFECT_RANDOM_VORTICES = 1 << 0
EFFECT_FIXED_VORTICES = 1 << 1
EFFECT_INTERACTION = 1 << 2
EFFECT_BUOYANCY = 1 << 3
EFFECT_WIND = 1 << 4
EFFECT_VORTEX_DRIFT = 1 << 5
EFFECT_TEMPERATURE_FADE = 1 << 6
EFFECT_ALL = 0x7F


class Result(enum.IntEnum):
    """flame_result: the result codes of the C API (stable values)."""

    OK = 0
    INVALID_ARGUMENT = 1
    OUT_OF_MEMORY = 2
    NOT_FOUND = 3
    PARSE = 4
    INTERNAL = 5


def result_string(code: int) -> str:
    """flame_result_string: the library's English name for a result code."""
    return _L.flame_result_string(int(code)).decode("utf-8", "replace")


class FlameError(Exception):
    """A call into libflame3d failed.

    Attributes:
        code: the flame_result (a :class:`Result` when the value is known).
        name: flame_result_string(code), e.g. ``"invalid argument"``.
        message: the library's message (flame_last_error), naming the
            argument and its allowed range; may be empty.
    """

    code: Union[Result, int]
    name: str
    message: str

    def __init__(self, code: int, message: str = "") -> None:
        try:
            self.code = Result(code)
        except ValueError:
            self.code = int(code)
        self.name = result_string(code)
        self.message = message
        super().__init__(int(code), message)

    def __str__(self) -> str:
        return f"{self.name}: {self.message}" if self.message else self.name

    def __repr__(self) -> str:
        return f"{type(self).__name__}(code={int(self.code)}, message={self.message!r})"


class InvalidArgumentError(FlameError, ValueError):
    """FLAME_ERR_INVALID_ARGUMENT: NULL, out of range, NaN, wrong size."""


class OutOfMemoryError(FlameError, MemoryError):
    """FLAME_ERR_OUT_OF_MEMORY: an allocation at creation failed."""


class NotFoundError(FlameError, KeyError):
    """FLAME_ERR_NOT_FOUND: unknown preset or parameter name."""


class ParseError(FlameError, ValueError):
    """FLAME_ERR_PARSE: text that could not be parsed."""


class InternalError(FlameError):
    """FLAME_ERR_INTERNAL: a bug in the library; please report it."""


class FlameClosedError(InvalidArgumentError):
    """The Flame was closed (destroyed) and can no longer be used."""

    def __init__(self, message: str = "this Flame is closed; create a new flame3d.Flame") -> None:
        super().__init__(Result.INVALID_ARGUMENT, message)


_ERROR_CLASSES = {
    Result.INVALID_ARGUMENT: InvalidArgumentError,
    Result.OUT_OF_MEMORY: OutOfMemoryError,
    Result.NOT_FOUND: NotFoundError,
    Result.PARSE: ParseError,
    Result.INTERNAL: InternalError,
}


def _error(code: int, message: str) -> FlameError:
    """The FlameError subclass for code."""
    return _ERROR_CLASSES.get(code, FlameError)(code, message)  # type: ignore[call-overload]


def _decode(s: Optional[bytes]) -> str:
    return s.decode("utf-8", "replace") if s else ""


def _check(rc: int, handle: Any) -> None:
    """Raise the FlameError for rc, reading flame_last_error(handle) at once
    (it is only valid until the next call on the handle)."""
    if rc != 0:
        raise _error(rc, _decode(_L.flame_last_error(handle)))


# ---- argument conversion --------------------------------------------------------


def _integer(value: Any, what: str, lo: int, hi: int) -> int:
    """value as an int in [lo, hi]; ctypes would silently wrap larger ones."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{what} must be an integer, not {type(value).__name__}")
    v = int(value)
    if not lo <= v <= hi:
        raise InvalidArgumentError(Result.INVALID_ARGUMENT, f"{what} = {v} is out of range [{lo}, {hi}]")
    return v


def _real(value: Any, what: str) -> float:
    if isinstance(value, (str, bytes)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{what} must be a number, not {type(value).__name__}")
    return float(value)


def _vec3(value: Vec3, what: str) -> Any:
    try:
        items = [_real(x, what) for x in value]
    except TypeError:
        raise TypeError(f"{what} must be a sequence of 3 numbers, not {value!r}") from None
    if len(items) != 3:
        raise InvalidArgumentError(Result.INVALID_ARGUMENT, f"{what} must have 3 components, got {len(items)}")
    return (c_float * 3)(*items)


def _check_image_size(width: Any, height: Any) -> Tuple[int, int]:
    w = _integer(width, "width", -(1 << 31), (1 << 31) - 1)
    h = _integer(height, "height", -(1 << 31), (1 << 31) - 1)
    # Checked here so that no buffer is allocated for a size the library refuses.
    if not (1 <= w <= _MAX_SIDE and 1 <= h <= _MAX_SIDE and w * h <= _MAX_PIXELS):
        raise InvalidArgumentError(
            Result.INVALID_ARGUMENT,
            f"image {w}x{h}: width and height must be in [1, {_MAX_SIDE}] and width * height <= 2^28",
        )
    return w, h


# ---- module functions --------------------------------------------------------------


def version() -> str:
    """The linked library's version, "MAJOR.MINOR.PATCH" (flame_version_string)."""
    return _decode(_L.flame_version_string())


def version_number() -> int:
    """The linked library's version as MAJOR*10000 + MINOR*100 + PATCH."""
    return int(_L.flame_version_number())


def presets() -> List[str]:
    """Names of the built-in presets, e.g. ``["candle", "bonfire"]``."""
    names = []
    for i in range(int(_L.flame_preset_count())):
        name = _L.flame_preset_name(i)
        if name is not None:
            names.append(_decode(name))
    return names


ParamInfo = namedtuple("ParamInfo", ["min", "max", "default"])
ParamInfo.__doc__ = """Bounds and default of a parameter (default: the candle preset's value)."""


def _param_info_by_id(pid: int) -> Tuple[str, ParamInfo]:
    name = c_char_p()
    lo, hi, default = c_double(), c_double(), c_double()
    rc = _L.flame_param_info(pid, byref(name), byref(lo), byref(hi), byref(default))
    if rc != 0:
        raise _error(rc, f"no parameter with id {pid}")
    return _decode(name.value), ParamInfo(lo.value, hi.value, default.value)


_PARAM_NAMES: Tuple[str, ...] = tuple(_param_info_by_id(i)[0] for i in range(int(_L.flame_param_count())))


def param_names() -> List[str]:
    """Names of all parameters in id order, e.g. ``"buoyancy.k"``."""
    return list(_PARAM_NAMES)


def _param_id(name: Any) -> int:
    """flame_param_find, raising NotFoundError (a KeyError) for unknown names."""
    if not isinstance(name, str):
        raise TypeError(f"parameter names are str, not {type(name).__name__}")
    pid = c_int32(-1)
    rc = Result.NOT_FOUND if "\0" in name else _L.flame_param_find(name.encode("utf-8"), byref(pid))
    if rc != 0:
        # flame_param_find has no handle, so no library message: build one.
        close = difflib.get_close_matches(name, _PARAM_NAMES, n=3)
        hint = f"; did you mean {', '.join(map(repr, close))}?" if close else "; see flame3d.param_names()"
        raise _error(rc, f"unknown parameter {name!r}{hint}")
    return pid.value


def param_info(name: str) -> ParamInfo:
    """(min, max, default) of the parameter called name."""
    return _param_info_by_id(_param_id(name))[1]


# ---- camera ---------------------------------------------------------------------------


class Camera:
    """A flame_camera: view (world -> eye) and proj (eye -> clip) matrices,
    column-major 4x4 with OpenGL conventions.

    Make one with :func:`camera_look_at` / :meth:`Flame.camera_look_at`,
    :meth:`Flame.default_camera`, or from your own matrices:
    ``Camera(view=16 floats, proj=16 floats)`` (column-major).
    """

    __slots__ = ("_c",)

    def __init__(self, view: Optional[Sequence[float]] = None, proj: Optional[Sequence[float]] = None) -> None:
        self._c = _CCamera()
        if (view is None) != (proj is None):
            raise TypeError("give both view and proj, or neither")
        if view is not None and proj is not None:
            for field, values in (("view", view), ("proj", proj)):
                items = [_real(x, field) for x in values]
                if len(items) != 16:
                    raise InvalidArgumentError(
                        Result.INVALID_ARGUMENT, f"{field} must have 16 floats (column-major 4x4), got {len(items)}"
                    )
                getattr(self._c, field)[:] = items

    @classmethod
    def look_at(
        cls,
        eye: Vec3,
        target: Vec3,
        up: Vec3,
        fov_y_degrees: float,
        aspect: float,
        near: float,
        far: float,
    ) -> "Camera":
        """gluLookAt(eye, target, up) and gluPerspective(fov_y_degrees, aspect,
        near, far). fov in (0, 180), aspect > 0, 0 < near < far, eye != target,
        up not parallel to the view direction."""
        cam = cls()
        e, t, u = _vec3(eye, "eye"), _vec3(target, "target"), _vec3(up, "up")
        rc = _L.flame_camera_look_at(
            byref(cam._c),
            e,
            t,
            u,
            _real(fov_y_degrees, "fov_y_degrees"),
            _real(aspect, "aspect"),
            _real(near, "near"),
            _real(far, "far"),
        )
        # flame_camera_look_at takes no handle: its message, if any, is not
        # reachable, so say what the header requires.
        if rc != 0:
            raise _error(
                rc,
                f"camera_look_at(eye={tuple(e)}, target={tuple(t)}, up={tuple(u)}, fov_y_degrees={fov_y_degrees}, "
                f"aspect={aspect}, near={near}, far={far}): need fov in (0, 180), aspect > 0, 0 < near < far, "
                "eye != target, up not parallel to the view direction, all finite",
            )
        return cam

    @property
    def view(self) -> Tuple[float, ...]:
        """The view matrix (world -> eye), 16 floats, column-major."""
        return tuple(self._c.view)

    @property
    def proj(self) -> Tuple[float, ...]:
        """The projection matrix (eye -> clip), 16 floats, column-major."""
        return tuple(self._c.proj)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Camera):
            return NotImplemented
        return self.view == other.view and self.proj == other.proj

    __hash__ = None  # type: ignore[assignment]  (mutable through ctypes)

    def __repr__(self) -> str:
        return f"Camera(view={list(self.view)!r}, proj={list(self.proj)!r})"


def camera_look_at(
    eye: Vec3, target: Vec3, up: Vec3, fov_y_degrees: float, aspect: float, near: float, far: float
) -> Camera:
    """A :class:`Camera` as gluLookAt + gluPerspective; see :meth:`Camera.look_at`."""
    return Camera.look_at(eye, target, up, fov_y_degrees, aspect, near, far)


# ---- stats and params -----------------------------------------------------------------------


@dataclass(frozen=True)
class Stats:
    """flame_stats: counters of a flame."""

    particles: int  #: live particles
    vortices: int  #: vortices in the field, random and fixed
    steps: int  #: substeps taken since creation or reset
    emitted: int  #: particles born (including dropped ones)
    dropped: int  #: births refused because max_particles were alive
    time: float  #: simulated seconds since creation or reset


class Params(MutableMapping):
    """A live dict-like view of a flame's parameters, keyed by the library's
    names (``"buoyancy.k"``, ...), values are floats.

    Setting a value outside its bounds (see :meth:`info`) raises
    :class:`InvalidArgumentError` and keeps the old value; an unknown name
    raises :class:`NotFoundError` (a KeyError). Parameters cannot be deleted.
    ``update()`` sets one at a time, in order, and stops at the first refusal.
    """

    __slots__ = ("_flame",)

    def __init__(self, flame: "Flame") -> None:
        self._flame = flame

    def __getitem__(self, name: str) -> float:
        pid = _param_id(name)
        value = c_double()
        with self._flame._lock:
            handle = self._flame._live()
            _check(_L.flame_get_param(handle, pid, byref(value)), handle)
        return value.value

    def __setitem__(self, name: str, value: float) -> None:
        pid = _param_id(name)
        v = _real(value, name)
        with self._flame._lock:
            handle = self._flame._live()
            _check(_L.flame_set_param(handle, pid, v), handle)

    def __delitem__(self, name: str) -> None:
        raise TypeError("flame parameters cannot be deleted; set a value instead")

    def __iter__(self) -> Iterator[str]:
        return iter(_PARAM_NAMES)

    def __len__(self) -> int:
        return len(_PARAM_NAMES)

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name in _PARAM_NAMES

    def info(self, name: str) -> ParamInfo:
        """(min, max, default) of a parameter; default is the candle preset's."""
        return param_info(name)

    def __repr__(self) -> str:
        if self._flame.closed:
            return "<flame3d.Params of a closed Flame>"
        return f"Params({dict(self.items())!r})"


# ---- the flame ----------------------------------------------------------------------------


class Flame:
    """A simulated flame (flame_t): its vortex field, particles and parameters.

    Args:
        preset: a name from :func:`presets`, or None for the library's
            default (the candle).
        seed: any integer in [0, 2^64); same seed, same flame. None: the
            library's default.
        max_particles: particle capacity, reserved now; 1 .. 16777216. None:
            the library's default.

    Use it as a context manager, or call :meth:`close`; a closed flame
    raises :class:`FlameClosedError`. Calls on one Flame are serialised by a
    lock, so it may be shared between threads (different Flames run in
    parallel: ctypes releases the GIL during calls).
    """

    def __init__(
        self,
        preset: Optional[str] = None,
        *,
        seed: Optional[int] = None,
        max_particles: Optional[int] = None,
        scene: Optional[str] = None,
        scene_file: Optional[Union[str, "os.PathLike[str]"]] = None,
    ) -> None:
        """preset: a built-in preset's name (flame3d.presets()); scene: the
        text of a scene file (TOML, docs/scenes.md), scene_file: its path.
        A scene wins over preset; a bad one raises ParseError with the line
        and column."""
        self._handle: Any = None  # so that __repr__/close work if creation fails
        self._lock = threading.RLock()
        cfg = _CConfig()
        _L.flame_config_init(byref(cfg))  # the library's defaults, never ours
        if max_particles is not None:
            cfg.max_particles = _integer(max_particles, "max_particles", 0, (1 << 32) - 1)
        if seed is not None:
            cfg.seed = _integer(seed, "seed", 0, (1 << 64) - 1)
        # Kept alive as long as the flame: the header does not say whether
        # flame_create copies the string.
        self._preset_bytes: Optional[bytes] = None
        if preset is not None:
            if not isinstance(preset, str):
                raise TypeError(f"preset must be a str, not {type(preset).__name__}")
            if "\0" in preset:
                raise NotFoundError(Result.NOT_FOUND, f"unknown preset {preset!r}; see flame3d.presets()")
            self._preset_bytes = preset.encode("utf-8")
            cfg.preset = self._preset_bytes
        if scene is not None and scene_file is not None:
            raise TypeError("give scene or scene_file, not both")
        if scene_file is not None:
            with open(scene_file, "r", encoding="utf-8") as f:
                scene = f.read()
        self._scene_bytes: Optional[bytes] = None
        if scene is not None:
            if not isinstance(scene, str):
                raise TypeError(f"scene must be a str, not {type(scene).__name__}")
            self._scene_bytes = scene.encode("utf-8")
            cfg.scene_text = self._scene_bytes
        handle = _CHandle()
        rc = _L.flame_create(byref(cfg), byref(handle))
        if rc != 0:
            raise _error(rc, _decode(_L.flame_last_error(None)))
        if not handle:
            raise InternalError(Result.INTERNAL, "flame_create returned FLAME_OK and a NULL flame")
        self._handle = handle
        self._finalizer = weakref.finalize(self, _L.flame_destroy, handle)
        #: The preset asked for (None: the library's default).
        self.preset: Optional[str] = preset
        #: The seed in use.
        self.seed: int = int(cfg.seed)
        #: The particle capacity.
        self.max_particles: int = int(cfg.max_particles)

    # -- lifetime

    def _live(self) -> Any:
        """The handle; raises FlameClosedError after close(). Call under _lock."""
        if self._handle is None:
            raise FlameClosedError()
        return self._handle

    def close(self) -> None:
        """Destroy the flame (flame_destroy). Idempotent."""
        with self._lock:
            if self._handle is not None:
                self._handle = None
                self._finalizer()

    @property
    def closed(self) -> bool:
        """True after :meth:`close`."""
        return self._handle is None

    def __reduce__(self) -> Any:
        # A copy would share the C handle and destroy it twice.
        raise TypeError("flame3d.Flame cannot be copied or pickled; create another Flame with the same seed")

    def __enter__(self) -> "Flame":
        with self._lock:
            self._live()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        if self._handle is None:
            return "<flame3d.Flame (closed)>"
        return (
            f"<flame3d.Flame preset={self.preset!r} seed={self.seed} "
            f"t={self.time:.4g}s particles={self.particle_count}>"
        )

    # -- simulation

    def step(self, dt: float) -> None:
        """Advance by dt >= 0 seconds (flame_step); usually 1/24 or one frame."""
        d = _real(dt, "dt")
        with self._lock:
            handle = self._live()
            _check(_L.flame_step(handle, d), handle)

    def reset(self) -> None:
        """Back to t = 0 with the same seed and the current parameters."""
        with self._lock:
            handle = self._live()
            _check(_L.flame_reset(handle), handle)

    @property
    def params(self) -> Params:
        """The parameters, as a live MutableMapping: ``f.params["buoyancy.k"] = 2``."""
        return Params(self)

    @property
    def particle_count(self) -> int:
        """Number of live particles."""
        with self._lock:
            return int(_L.flame_particle_count(self._live()))

    @property
    def time(self) -> float:
        """Simulated seconds since creation or reset."""
        return self.stats().time

    def stats(self) -> Stats:
        """The flame's counters (flame_get_stats)."""
        s = _CStats()
        s.struct_size = sizeof(_CStats)  # the fields this binding knows (48 bytes in 0.1)
        with self._lock:
            handle = self._live()
            _check(_L.flame_get_stats(handle, byref(s)), handle)
        return Stats(
            particles=int(s.particles),
            vortices=int(s.vortices),
            steps=int(s.steps),
            emitted=int(s.emitted),
            dropped=int(s.dropped),
            time=float(s.time),
        )

    def state_hash(self) -> int:
        """A 64-bit hash of everything that decides the flame's future
        (flame_state_hash): equal hashes, the same flame. Use it to check
        determinism or that a refused call changed nothing. Stable within one
        library version and platform."""
        h = c_uint64()
        with self._lock:
            handle = self._live()
            _check(_L.flame_state_hash(handle, byref(h)), handle)
        return int(h.value)

    def particles(self) -> Tuple[Any, Any]:
        """The live particles, oldest first: (positions, temperatures).

        With numpy: float32 arrays of shape (n, 3) and (n,). Without: a list
        of (x, y, z) tuples and a list of floats.
        """
        np = _np
        with self._lock:
            handle = self._live()
            n = int(_L.flame_particle_count(handle))
            count = c_uint32()
            if np is not None:
                pos = np.empty((n, 3), dtype=np.float32)
                temp = np.empty(n, dtype=np.float32)
                fp = POINTER(c_float)
                rc = _L.flame_get_particles(handle, pos.ctypes.data_as(fp), temp.ctypes.data_as(fp), n, byref(count))
                _check(rc, handle)
                m = count.value
                return pos[:m], temp[:m]
            cpos = (c_float * (3 * n))()
            ctemp = (c_float * n)()
            _check(_L.flame_get_particles(handle, cpos, ctemp, n, byref(count)), handle)
        m = count.value
        flat = list(cpos)
        positions = [(flat[3 * i], flat[3 * i + 1], flat[3 * i + 2]) for i in range(m)]
        return positions, list(ctemp)[:m]

    # -- cameras

    def default_camera(self, aspect: float = 1.0) -> Camera:
        """The preset's camera framing the whole flame, for width/height = aspect."""
        cam = Camera()
        a = _real(aspect, "aspect")
        with self._lock:
            handle = self._live()
            _check(_L.flame_default_camera(handle, a, byref(cam._c)), handle)
        return cam

    def camera_look_at(
        self,
        eye: Vec3,
        target: Vec3,
        up: Vec3,
        fov_y_degrees: float,
        aspect: float,
        near: float,
        far: float,
    ) -> Camera:
        """A camera as gluLookAt + gluPerspective; see :meth:`Camera.look_at`."""
        return Camera.look_at(eye, target, up, fov_y_degrees, aspect, near, far)

    def _camera(self, camera: Optional[Camera], aspect: float) -> Camera:
        if camera is None:
            return self.default_camera(aspect)
        if not isinstance(camera, Camera):
            raise TypeError(f"camera must be a flame3d.Camera or None, not {type(camera).__name__}")
        return camera

    # -- rendering

    @property
    def effects(self) -> int:
        """The enabled effects, a mask of the EFFECT_* bits (flame_get_effects);
        assign a mask to change them (flame_set_effects)."""
        m = c_uint32()
        with self._lock:
            handle = self._live()
            _check(_L.flame_get_effects(handle, byref(m)), handle)
        return int(m.value)

    @effects.setter
    def effects(self, mask: int) -> None:
        m = _integer(mask, "effects", 0, (1 << 32) - 1)
        with self._lock:
            handle = self._live()
            _check(_L.flame_set_effects(handle, m), handle)

    @property
    def threads(self) -> int:
        """The workers the step and the renders run on (flame_get_threads);
        assign 1 .. 64 to use the built-in pool with that many threads
        (flame_set_threads). Results are bit for bit the same for any count."""
        n = c_uint32()
        with self._lock:
            handle = self._live()
            _check(_L.flame_get_threads(handle, byref(n)), handle)
        return int(n.value)

    @threads.setter
    def threads(self, count: int) -> None:
        n = _integer(count, "threads", 0, (1 << 32) - 1)
        with self._lock:
            handle = self._live()
            _check(_L.flame_set_threads(handle, n), handle)

    @property
    def thread_spin(self) -> float:
        """Seconds the built-in pool's threads wait for the next job spinning
        before they sleep (flame_get_thread_spin); assign 0 .. 1
        (flame_set_thread_spin). Above a frame's time, the threads never sleep
        between frames (and keep their cores busy). Results do not depend on it."""
        v = c_double()
        with self._lock:
            handle = self._live()
            _check(_L.flame_get_thread_spin(handle, byref(v)), handle)
        return float(v.value)

    @thread_spin.setter
    def thread_spin(self, seconds: float) -> None:
        with self._lock:
            handle = self._live()
            _check(_L.flame_set_thread_spin(handle, float(seconds)), handle)

    def set_transform(self, matrix: Optional[Sequence[float]]) -> None:
        """Place the flame in the world (flame_set_transform): 16 floats,
        column-major affine flame-to-world; None for the identity."""
        with self._lock:
            handle = self._live()
            if matrix is None:
                _check(_L.flame_set_transform(handle, None), handle)
                return
            values = [float(v) for v in matrix]
            if len(values) != 16:
                raise InvalidArgumentError(Result.INVALID_ARGUMENT, f"a transform has 16 values, got {len(values)}")
            arr = (c_float * 16)(*values)
            _check(_L.flame_set_transform(handle, arr), handle)

    def render_float(self, width: int, height: int, camera: Optional[Camera] = None) -> Any:
        """The image before its 8-bit conversion (flame_render_float): the
        unclamped linear sums, RGBA float32, row 0 at the top. A numpy array of
        shape (height, width, 4), or an array.array('f') without numpy."""
        w, h = _check_image_size(width, height)
        np = _np
        with self._lock:
            handle = self._live()
            cam = self._camera(camera, w / h)
            if np is not None:
                buf = np.empty((h, w, 4), dtype=np.float32)
                ptr = buf.ctypes.data_as(POINTER(c_float))
            else:
                import array

                buf = array.array("f", bytes(4 * 4 * w * h))
                ptr = (c_float * len(buf)).from_buffer(buf)
            _check(_L.flame_render_float(handle, byref(cam._c), ptr, w, h, 16 * w), handle)
        return buf

    def render(self, width: int, height: int, camera: Optional[Camera] = None, *, out: Any = None) -> Any:
        """Render an RGBA8 image, row 0 at the top (flame_render_rgba).

        camera None: :meth:`default_camera` for width/height. Returns a new
        numpy uint8 array of shape (height, width, 4), or a bytearray of
        height*width*4 bytes without numpy. out: render into this buffer
        instead and return it: a writable uint8 numpy array of shape
        (height, width, 4) whose rows may be strided (pixels contiguous), or
        any writable buffer of at least height*width*4 bytes.
        """
        w, h = _check_image_size(width, height)
        np = _np
        with self._lock:
            handle = self._live()
            cam = self._camera(camera, w / h)
            if out is None:
                stride = 4 * w
                if np is not None:
                    buf = np.empty((h, w, 4), dtype=np.uint8)
                    ptr = buf.ctypes.data_as(POINTER(c_uint8))
                else:
                    buf = bytearray(h * stride)
                    ptr = (c_uint8 * len(buf)).from_buffer(buf)
            else:
                buf = out
                ptr, stride = _out_pointer(out, w, h)
            _check(_L.flame_render_rgba(handle, byref(cam._c), ptr, w, h, stride), handle)
        return buf

    def save_png(
        self, path: Union[str, "os.PathLike[str]"], width: int, height: int, camera: Optional[Camera] = None
    ) -> None:
        """Render (see :meth:`render`) and write an RGBA PNG to path."""
        image = self.render(width, height, camera)
        write_png(path, image, int(width), int(height))

    def mesh(self, camera: Optional[Camera] = None, aspect: float = 1.0) -> Any:
        """The triangles :meth:`render` draws for camera (flame_build_mesh),
        3 vertices each, in world space; draw them additively to get the same
        image.

        camera None: :meth:`default_camera` for aspect. Returns a float32
        numpy array of shape (n, 6): x, y, z, r, g, b; without numpy, a list
        of 6-tuples.
        """
        np = _np
        with self._lock:
            handle = self._live()
            cam = self._camera(camera, aspect)
            count = c_uint32()
            _check(_L.flame_build_mesh(handle, byref(cam._c), None, 0, byref(count)), handle)
            n = count.value
            if np is not None:
                verts = np.empty((n, 6), dtype=np.float32)
                if n:
                    ptr = verts.ctypes.data_as(POINTER(_CVertex))
                    _check(_L.flame_build_mesh(handle, byref(cam._c), ptr, n, byref(count)), handle)
                return verts[: count.value]
            cverts = (_CVertex * n)()
            if n:
                _check(_L.flame_build_mesh(handle, byref(cam._c), cverts, n, byref(count)), handle)
        return [tuple(v.position) + tuple(v.color) for v in cverts[: count.value]]


def _out_pointer(out: Any, w: int, h: int) -> Tuple[Any, int]:
    """Pointer and row stride for a caller's render buffer; checks its size."""
    np = _np
    if np is not None and isinstance(out, np.ndarray):
        if out.dtype != np.uint8 or out.shape != (h, w, 4):
            raise InvalidArgumentError(
                Result.INVALID_ARGUMENT, f"out must be uint8 of shape {(h, w, 4)}, got {out.dtype} {out.shape}"
            )
        if not out.flags.writeable:
            raise InvalidArgumentError(Result.INVALID_ARGUMENT, "out is read-only")
        if out.strides[1:] != (4, 1) or not 4 * w <= out.strides[0] < (1 << 31):
            raise InvalidArgumentError(
                Result.INVALID_ARGUMENT,
                f"out must have contiguous pixels and a positive row stride >= {4 * w}, got strides {out.strides}",
            )
        return out.ctypes.data_as(POINTER(c_uint8)), int(out.strides[0])
    try:
        view = memoryview(out)
    except TypeError:
        raise TypeError(f"out must be a writable buffer, not {type(out).__name__}") from None
    with view:
        if view.readonly or not view.c_contiguous:
            raise InvalidArgumentError(Result.INVALID_ARGUMENT, "out must be a writable, contiguous buffer")
        if view.nbytes < 4 * w * h:
            raise InvalidArgumentError(
                Result.INVALID_ARGUMENT, f"out has {view.nbytes} bytes, {w}x{h} RGBA needs {4 * w * h}"
            )
    return (c_uint8 * (4 * w * h)).from_buffer(out), 4 * w
