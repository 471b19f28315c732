"""unittest suite of the flame3d ctypes binding (standard library only).

Run from the repository root:

    FLAME3D_LIBRARY=build/libflame3d.so PYTHONPATH=bindings/python \\
        python3 -m unittest discover -s bindings/python/tests -v

Every behaviour test runs twice when numpy is importable: once returning
numpy arrays and once forced onto the plain-Python fallback
(flame3d.use_numpy(False)); without numpy only the fallback runs.
"""

from __future__ import annotations

import math
import os
import re
import struct
import subprocess
import sys
import tempfile
import threading
import unittest
import zlib
from pathlib import Path
from typing import Any, List, Tuple

import flame3d

HAVE_NUMPY = flame3d._numpy_module is not None
PACKAGE_PARENT = str(Path(flame3d.__file__).resolve().parent.parent)
DT = 1 / 24

HEADER = Path(__file__).resolve().parents[3] / "include" / "flame3d.h"


def header_params() -> List[Tuple[str, int, float, float, bool]]:
    """(name, id, min, max, is_integer) of each parameter documented in
    flame3d.h's flame_param enum, in order; [] when the header is not here."""
    if not HEADER.is_file():
        return []
    text = HEADER.read_text()
    block = text[text.index("typedef enum flame_param {") : text.index("} flame_param;")]
    params = []
    for doc, pid in re.findall(r"/\*\*(.*?)\*/\s*FLAME_PARAM_\w+\s*=\s*(\d+)\s*,", block, re.S):
        name = re.search(r'"([^"]+)"', doc).group(1)  # type: ignore[union-attr]
        bounds = re.search(r"[\[{]\s*([-+0-9.e]+)\s*,\s*([-+0-9.e]+)\s*[\]}]", doc)
        assert bounds, f"no bounds documented for {name}"
        params.append((name, int(pid), float(bounds.group(1)), float(bounds.group(2)), "Integer" in doc))
    return params


HEADER_PARAMS = header_params()
# The names of flame3d.h 0.1.0 as first written: later versions only append.
FIRST_PARAMS = [
    "sim.max_substep",
    "particle.lifetime",
    "emit.rate",
    "emit.grid",
    "emit.size",
    "emit.jitter",
    "buoyancy.k",
    "temperature.max",
    "temperature.curve",
    "interaction.k",
    "vortex.count",
    "vortex.radius_min",
    "vortex.radius_max",
    "vortex.core_ratio",
    "vortex.speed_min",
    "vortex.speed_max",
    "vortex.lifetime_min",
    "vortex.lifetime_max",
    "color.r",
    "color.g",
    "color.b",
    "color.threshold",
    "render.radius",
    "render.triangles",
]


def run_seconds(f: flame3d.Flame, seconds: float, dt: float = DT) -> None:
    for _ in range(round(seconds / dt)):
        f.step(dt)


def front_camera(aspect: float = 1.0) -> flame3d.Camera:
    """A camera 3 units in front of the flame (+z), looking at its middle."""
    return flame3d.camera_look_at((0, 0.5, 3), (0, 0.5, 0), (0, 1, 0), 45.0, aspect, 0.1, 100.0)


def pixel_bytes(image: Any) -> bytes:
    return image.tobytes() if hasattr(image, "tobytes") else bytes(image)


def as_tuples(rows: Any) -> List[Tuple[float, ...]]:
    if hasattr(rows, "tolist"):
        rows = rows.tolist()
    return [tuple(r) for r in rows]


def as_floats(values: Any) -> List[float]:
    return [float(v) for v in (values.tolist() if hasattr(values, "tolist") else values)]


def png_chunks(data: bytes) -> List[Tuple[bytes, bytes]]:
    """(type, body) of every chunk, checking each CRC."""
    chunks = []
    pos = 8
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length : pos + 12 + length])
        assert zlib.crc32(kind + body) & 0xFFFFFFFF == crc, f"bad CRC in {kind!r}"
        chunks.append((kind, body))
        pos += 12 + length
    return chunks


class ModuleTest(unittest.TestCase):
    """Module-level functions, errors and the library lookup."""

    def test_version_matches_header(self) -> None:
        header = HEADER.read_text() if HEADER.is_file() else ""
        if header:
            want = tuple(int(re.search(r"#define FLAME_VERSION_%s (\d+)" % part, header).group(1))
                         for part in ("MAJOR", "MINOR", "PATCH"))
        else:
            want = (0, 3, 0)
        self.assertEqual(flame3d.HEADER_VERSION, want)
        self.assertEqual(flame3d.version(), ".".join(map(str, want)))
        self.assertEqual(flame3d.version_number(), want[0] * 10000 + want[1] * 100 + want[2])
        self.assertEqual(flame3d.__version__, ".".join(map(str, want)))

    def test_config_struct_matches_library(self) -> None:
        # flame_config_init writes sizeof(flame_config) of the library: a
        # shorter ctypes struct would be overrun.
        import ctypes

        from flame3d import _lib

        buf = (ctypes.c_uint8 * 1024)(*([0xA5] * 1024))
        _lib.LIB.flame_config_init(ctypes.cast(buf, ctypes.POINTER(_lib.FlameConfig)))
        written = int.from_bytes(bytes(buf[:4]), sys.byteorder)
        self.assertEqual(written, ctypes.sizeof(_lib.FlameConfig))

    def test_presets(self) -> None:
        names = flame3d.presets()
        self.assertIn("candle", names)
        self.assertIn("bonfire", names)
        self.assertTrue(all(isinstance(n, str) and n for n in names))

    def test_param_names_are_stable(self) -> None:
        names = flame3d.param_names()
        self.assertEqual(names[: len(FIRST_PARAMS)], FIRST_PARAMS)
        self.assertEqual(len(set(names)), len(names))

    @unittest.skipUnless(HEADER_PARAMS, "flame3d.h is not beside the binding")
    def test_params_match_header(self) -> None:
        """Names, ids and bounds of the library are those its header documents."""
        self.assertEqual(flame3d.param_names(), [name for name, *_ in HEADER_PARAMS])
        for name, pid, lo, hi, _ in HEADER_PARAMS:
            self.assertEqual(flame3d._param_id(name), pid, name)
            info = flame3d.param_info(name)
            self.assertEqual((info.min, info.max), (lo, hi), name)

    @unittest.skipUnless(HEADER_PARAMS, "flame3d.h is not beside the binding")
    def test_integer_params_refuse_fractions(self) -> None:
        with flame3d.Flame() as f:
            for name, _, lo, hi, integer in HEADER_PARAMS:
                if not integer:
                    continue
                old = f.params[name]
                with self.subTest(name=name), self.assertRaises(flame3d.InvalidArgumentError) as cm:
                    f.params[name] = lo + 0.5
                self.assertIn(name, cm.exception.message)
                self.assertEqual(f.params[name], old)

    def test_param_info(self) -> None:
        for name in flame3d.param_names():
            lo, hi, default = flame3d.param_info(name)
            self.assertLessEqual(lo, default, name)
            self.assertLessEqual(default, hi, name)
        info = flame3d.param_info("buoyancy.k")
        self.assertEqual((info.min, info.max), (-1e4, 1e4))
        self.assertEqual(flame3d.param_info("render.triangles")[:2], (3.0, 64.0))
        self.assertAlmostEqual(flame3d.param_info("sim.max_substep").default, 1 / 24)

    def test_param_info_unknown(self) -> None:
        with self.assertRaises(flame3d.FlameError) as cm:
            flame3d.param_info("no.such")
        self.assertEqual(cm.exception.code, flame3d.Result.NOT_FOUND)
        self.assertIsInstance(cm.exception, KeyError)
        with self.assertRaises(TypeError):
            flame3d.param_info(3)  # type: ignore[arg-type]

    def test_result_codes(self) -> None:
        for r in flame3d.Result:
            self.assertTrue(flame3d.result_string(r))
        err = flame3d.FlameError(3, "msg")
        self.assertEqual(err.code, 3)
        self.assertEqual(err.name, flame3d.result_string(3))
        self.assertIn("msg", str(err))
        self.assertIn(err.name, str(err))
        self.assertTrue(issubclass(flame3d.NotFoundError, flame3d.FlameError))
        self.assertTrue(issubclass(flame3d.NotFoundError, KeyError))
        self.assertTrue(issubclass(flame3d.InvalidArgumentError, ValueError))
        self.assertTrue(issubclass(flame3d.FlameClosedError, flame3d.FlameError))
        self.assertTrue(issubclass(flame3d.FlameError, Exception))

    def test_camera_look_at(self) -> None:
        cam = front_camera()
        self.assertEqual(len(cam.view), 16)
        self.assertEqual(len(cam.proj), 16)
        # A view matrix is a rigid motion: its last row is (0, 0, 0, 1).
        self.assertEqual([cam.view[3], cam.view[7], cam.view[11], cam.view[15]], [0.0, 0.0, 0.0, 1.0])
        self.assertEqual(cam, flame3d.Camera(view=cam.view, proj=cam.proj))
        self.assertEqual(flame3d.Camera.look_at((0, 0.5, 3), (0, 0.5, 0), (0, 1, 0), 45, 1, 0.1, 100), cam)

    def test_camera_look_at_refused(self) -> None:
        bad = [
            ((0, 0, 0), (0, 0, 0), (0, 1, 0), 45, 1, 0.1, 10),  # eye == target
            ((0, 0, 3), (0, 0, 0), (0, 0, 1), 45, 1, 0.1, 10),  # up parallel to view
            ((0, 0, 3), (0, 0, 0), (0, 1, 0), 180, 1, 0.1, 10),  # fov
            ((0, 0, 3), (0, 0, 0), (0, 1, 0), 45, 0, 0.1, 10),  # aspect
            ((0, 0, 3), (0, 0, 0), (0, 1, 0), 45, 1, 1, 0.5),  # near > far
            ((0, 0, 3), (0, 0, 0), (0, 1, 0), 45, 1, 0.1, math.inf),
        ]
        for args in bad:
            with self.subTest(args=args), self.assertRaises(flame3d.FlameError) as cm:
                flame3d.camera_look_at(*args)
            self.assertEqual(cm.exception.code, flame3d.Result.INVALID_ARGUMENT)
        with self.assertRaises(flame3d.InvalidArgumentError):
            flame3d.camera_look_at((0, 0), (0, 0, 0), (0, 1, 0), 45, 1, 0.1, 10)
        with self.assertRaises(TypeError):
            flame3d.camera_look_at("abc", (0, 0, 0), (0, 1, 0), 45, 1, 0.1, 10)  # type: ignore[arg-type]

    def _import_in_subprocess(self, env_extra: dict, code: str = "import flame3d") -> subprocess.CompletedProcess:
        env = dict(os.environ)
        env.update(env_extra)
        env["PYTHONPATH"] = PACKAGE_PARENT
        return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)

    def test_library_env_var_is_strict(self) -> None:
        missing = os.path.join(tempfile.gettempdir(), "no-such-dir", "libflame3d.so")
        proc = self._import_in_subprocess({"FLAME3D_LIBRARY": missing})
        self.assertNotEqual(proc.returncode, 0)
        self.assertIn("ImportError", proc.stderr)
        self.assertIn(missing, proc.stderr)

    def test_no_numpy_env_var(self) -> None:
        proc = self._import_in_subprocess(
            {"FLAME3D_NO_NUMPY": "1"},
            "import flame3d; f = flame3d.Flame(); print(flame3d.use_numpy(), type(f.render(4, 4)).__name__)",
        )
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertEqual(proc.stdout.split(), ["False", "bytearray"])

    def test_use_numpy_switch(self) -> None:
        before = flame3d.use_numpy()
        try:
            self.assertFalse(flame3d.use_numpy(False))
            if HAVE_NUMPY:
                self.assertTrue(flame3d.use_numpy(True))
        finally:
            flame3d.use_numpy(before)


class CreationTest(unittest.TestCase):
    """flame_create through Flame(): config handling and its errors."""

    def test_defaults(self) -> None:
        with flame3d.Flame() as f:
            self.assertIsNone(f.preset)
            self.assertEqual(f.seed, 1)
            self.assertEqual(f.max_particles, 16384)
            self.assertEqual(f.particle_count, 0)
            self.assertEqual(f.time, 0.0)

    def test_config_fields(self) -> None:
        with flame3d.Flame("bonfire", seed=2**64 - 1, max_particles=100) as f:
            self.assertEqual((f.preset, f.seed, f.max_particles), ("bonfire", 2**64 - 1, 100))
            run_seconds(f, 1.0)
            self.assertLessEqual(f.particle_count, 100)

    def test_unknown_preset(self) -> None:
        with self.assertRaises(flame3d.FlameError) as cm:
            flame3d.Flame("no-such-preset")
        self.assertEqual(cm.exception.code, flame3d.Result.NOT_FOUND)
        self.assertEqual(cm.exception.name, flame3d.result_string(3))
        self.assertTrue(cm.exception.message, "the library should say why creation failed")

    def test_max_particles_refused(self) -> None:
        for bad in (0, 16777217):
            with self.subTest(max_particles=bad), self.assertRaises(flame3d.FlameError) as cm:
                flame3d.Flame(max_particles=bad)
            self.assertEqual(cm.exception.code, flame3d.Result.INVALID_ARGUMENT)
            self.assertIn("max_particles", cm.exception.message)

    def test_integers_outside_the_c_type_are_refused_not_wrapped(self) -> None:
        with self.assertRaises(flame3d.InvalidArgumentError):
            flame3d.Flame(max_particles=2**32 + 16384)  # would wrap to 16384
        with self.assertRaises(flame3d.InvalidArgumentError):
            flame3d.Flame(seed=-1)
        with self.assertRaises(flame3d.InvalidArgumentError):
            flame3d.Flame(seed=2**64)
        with self.assertRaises(TypeError):
            flame3d.Flame(seed=1.5)  # type: ignore[arg-type]
        with self.assertRaises(TypeError):
            flame3d.Flame(preset=1)  # type: ignore[arg-type]


class FlameBehaviour:
    """Behaviour tests, mixed into one TestCase per container mode."""

    use_numpy = False

    def setUp(self) -> None:
        saved = flame3d.use_numpy()
        flame3d.use_numpy(self.use_numpy)
        self.addCleanup(flame3d.use_numpy, saved)
        self.flame = flame3d.Flame(preset="candle", seed=1, max_particles=16384)
        self.addCleanup(self.flame.close)

    # -- stepping and state

    def test_fresh_flame_is_empty(self) -> None:
        f = self.flame
        self.assertEqual(f.particle_count, 0)
        s = f.stats()
        self.assertEqual((s.particles, s.steps, s.emitted, s.dropped, s.time), (0, 0, 0, 0, 0.0))
        pos, temp = f.particles()
        self.assertEqual(len(pos), 0)
        self.assertEqual(len(temp), 0)

    def test_candle_two_seconds(self) -> None:
        f = self.flame
        run_seconds(f, 2.0)
        n = f.particle_count
        self.assertGreater(n, 0)
        self.assertLess(n, 200)
        self.assertAlmostEqual(f.time, 2.0, places=9)
        s = f.stats()
        self.assertIsInstance(s, flame3d.Stats)
        self.assertEqual(s.particles, n)
        self.assertGreaterEqual(s.emitted, n)
        self.assertEqual(s.dropped, 0)
        self.assertGreaterEqual(s.steps, 48)
        self.assertGreaterEqual(s.vortices, 0)

    def test_step_refuses_bad_dt_and_keeps_state(self) -> None:
        f = self.flame
        run_seconds(f, 0.5)
        before = (f.stats(), as_tuples(f.particles()[0]))
        for bad in (-DT, math.nan, math.inf):
            with self.subTest(dt=bad), self.assertRaises(flame3d.FlameError) as cm:
                f.step(bad)
            self.assertEqual(cm.exception.code, flame3d.Result.INVALID_ARGUMENT)
            self.assertTrue(cm.exception.message)
        f.step(0.0)
        self.assertEqual((f.stats(), as_tuples(f.particles()[0])), before)
        with self.assertRaises(TypeError):
            f.step("0.1")  # type: ignore[arg-type]

    def test_state_hash(self) -> None:
        f = self.flame
        fresh = f.state_hash()
        self.assertIsInstance(fresh, int)
        self.assertTrue(0 <= fresh < 1 << 64)
        run_seconds(f, 0.5)
        h = f.state_hash()
        self.assertNotEqual(h, fresh)
        self.assertEqual(f.state_hash(), h)  # reading it changes nothing
        # The same seed and steps, the same hash; another seed, another.
        with flame3d.Flame(preset="candle", seed=1) as g:
            run_seconds(g, 0.5)
            self.assertEqual(g.state_hash(), h)
        with flame3d.Flame(preset="candle", seed=2) as g:
            run_seconds(g, 0.5)
            self.assertNotEqual(g.state_hash(), h)
        # A refused call leaves the hash as it was; reset goes back to fresh.
        with self.assertRaises(flame3d.InvalidArgumentError):
            f.params["buoyancy.k"] = 1e9
        self.assertEqual(f.state_hash(), h)
        f.reset()
        self.assertEqual(f.state_hash(), fresh)
        f.close()
        with self.assertRaises(flame3d.FlameClosedError):
            f.state_hash()

    def test_reset(self) -> None:
        f = self.flame
        run_seconds(f, 1.0)
        first = as_tuples(f.particles()[0])
        f.reset()
        self.assertEqual(f.particle_count, 0)
        self.assertEqual(f.time, 0.0)
        run_seconds(f, 1.0)
        self.assertEqual(as_tuples(f.particles()[0]), first)

    def test_particles_shape(self) -> None:
        f = self.flame
        run_seconds(f, 1.0)
        pos, temp = f.particles()
        n = f.particle_count
        if self.use_numpy:
            import numpy as np

            self.assertIsInstance(pos, np.ndarray)
            self.assertEqual((pos.shape, pos.dtype), ((n, 3), np.float32))
            self.assertEqual((temp.shape, temp.dtype), ((n,), np.float32))
        else:
            self.assertIsInstance(pos, list)
            self.assertIsInstance(temp, list)
            self.assertEqual(len(pos), n)
            self.assertEqual(len(temp), n)
            self.assertTrue(all(isinstance(p, tuple) and len(p) == 3 for p in pos))
        self.assertTrue(all(math.isfinite(c) for p in as_tuples(pos) for c in p))
        self.assertTrue(all(math.isfinite(t) and t >= 0 for t in as_floats(temp)))

    def test_determinism(self) -> None:
        def positions(seed: int) -> Tuple[List[Tuple[float, ...]], List[float]]:
            with flame3d.Flame("candle", seed=seed) as g:
                run_seconds(g, 1.0)
                pos, temp = g.particles()
                return as_tuples(pos), as_floats(temp)

        a, b, c = positions(7), positions(7), positions(8)
        self.assertTrue(a[0])
        self.assertEqual(a, b)
        self.assertNotEqual(a[0], c[0])

    def test_flames_in_threads(self) -> None:
        results: List[Any] = [None, None]

        def work(i: int) -> None:
            with flame3d.Flame("candle", seed=3) as g:
                run_seconds(g, 1.0)
                results[i] = as_tuples(g.particles()[0])

        threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        self.assertTrue(results[0])
        self.assertEqual(results[0], results[1])

    # -- parameters

    def test_params_roundtrip(self) -> None:
        p = self.flame.params
        p["buoyancy.k"] = 2.0
        self.assertEqual(p["buoyancy.k"], 2.0)
        p["render.triangles"] = 7
        self.assertEqual(p["render.triangles"], 7.0)
        p.update({"color.r": 0.5, "color.g": 0.25})
        self.assertEqual((p["color.r"], p["color.g"]), (0.5, 0.25))

    def test_candle_starts_at_the_listed_defaults(self) -> None:
        p = self.flame.params
        for name in p:
            self.assertAlmostEqual(p[name], p.info(name).default, msg=name)

    def test_params_out_of_range_keeps_old_value(self) -> None:
        p = self.flame.params
        p["buoyancy.k"] = 2.0
        lo, hi, _ = p.info("buoyancy.k")
        for bad in (hi * 2, lo * 2, math.nan, math.inf):
            with self.subTest(value=bad), self.assertRaises(flame3d.FlameError) as cm:
                p["buoyancy.k"] = bad
            self.assertEqual(cm.exception.code, flame3d.Result.INVALID_ARGUMENT)
            self.assertIn("buoyancy.k", cm.exception.message)
            self.assertIn("buoyancy.k", str(cm.exception))
            self.assertEqual(p["buoyancy.k"], 2.0)
        with self.assertRaises(flame3d.FlameError) as cm:
            p["render.triangles"] = 3.5  # integer parameter
        self.assertIn("render.triangles", cm.exception.message)
        self.assertEqual(p["render.triangles"], p.info("render.triangles").default)
        with self.assertRaises(TypeError):
            p["buoyancy.k"] = "2"  # type: ignore[assignment]

    def test_params_unknown_name(self) -> None:
        p = self.flame.params
        for action in (lambda: p["no.such"], lambda: p.__setitem__("no.such", 1.0), lambda: p["buoyancy.k\0x"]):
            with self.assertRaises(flame3d.FlameError) as cm:
                action()
            self.assertEqual(cm.exception.code, flame3d.Result.NOT_FOUND)
            self.assertEqual(cm.exception.code, 3)
            self.assertIsInstance(cm.exception, KeyError)
        self.assertIsNone(p.get("no.such"))
        self.assertNotIn("no.such", p)
        self.assertIn("buoyancy.k", p)

    def test_params_mapping(self) -> None:
        p = self.flame.params
        names = flame3d.param_names()
        self.assertGreaterEqual(len(p), len(FIRST_PARAMS))
        self.assertEqual(len(p), len(names))
        self.assertEqual(list(p), names)
        d = dict(p)
        self.assertEqual(set(d), set(names))
        self.assertTrue(all(isinstance(v, float) for v in d.values()))
        self.assertEqual(p.info("buoyancy.k"), flame3d.param_info("buoyancy.k"))
        with self.assertRaises(TypeError):
            del p["buoyancy.k"]
        self.assertIn("buoyancy.k", repr(p))

    # -- rendering

    def test_render_type_and_size(self) -> None:
        img = self.flame.render(64, 48)
        if self.use_numpy:
            import numpy as np

            self.assertIsInstance(img, np.ndarray)
            self.assertEqual((img.shape, img.dtype), ((48, 64, 4), np.uint8))
            self.assertTrue(img.flags.c_contiguous)
        else:
            self.assertIsInstance(img, bytearray)
            self.assertEqual(len(img), 48 * 64 * 4)

    def test_render_black_before_step_lit_after(self) -> None:
        f = self.flame
        self.assertEqual(pixel_bytes(f.render(64, 64)), bytes(64 * 64 * 4))
        run_seconds(f, 2.0)
        data = pixel_bytes(f.render(64, 64))
        self.assertTrue(any(data), "a stepped candle renders something")
        for i in range(0, len(data), 4):  # A = max(R, G, B)
            self.assertEqual(data[i + 3], max(data[i : i + 3]))

    def test_render_cameras_and_out_buffers(self) -> None:
        f = self.flame
        run_seconds(f, 1.0)
        ref = pixel_bytes(f.render(40, 30))
        self.assertEqual(pixel_bytes(f.render(40, 30, f.default_camera(40 / 30))), ref)
        buf = bytearray(40 * 30 * 4)
        self.assertIs(f.render(40, 30, out=buf), buf)
        self.assertEqual(bytes(buf), ref)
        self.assertNotEqual(pixel_bytes(f.render(40, 30, front_camera(40 / 30))), bytes(len(ref)))
        with self.assertRaises(flame3d.InvalidArgumentError):
            f.render(40, 30, out=bytearray(10))
        with self.assertRaises(flame3d.InvalidArgumentError):
            f.render(40, 30, out=bytes(40 * 30 * 4))  # read-only
        if self.use_numpy:
            import numpy as np

            big = np.zeros((30, 50, 4), dtype=np.uint8)  # strided rows: a view of 40 columns
            view = big[:, 5:45]
            f.render(40, 30, out=view)
            self.assertEqual(view.tobytes(), ref)
            self.assertFalse(big[:, :5].any() or big[:, 45:].any(), "render wrote outside its rows")
            with self.assertRaises(flame3d.InvalidArgumentError):
                f.render(40, 30, out=np.zeros((30, 40, 4), dtype=np.float32))

    def test_render_refuses_bad_arguments(self) -> None:
        f = self.flame
        for w, h in ((0, 10), (10, -1), (65537, 1), (2**16, 2**13), (2**32 + 4, 4)):
            with self.subTest(size=(w, h)), self.assertRaises(flame3d.InvalidArgumentError):
                f.render(w, h)
        with self.assertRaises(TypeError):
            f.render(4.0, 4)  # type: ignore[arg-type]
        with self.assertRaises(TypeError):
            f.render(4, 4, camera="front")  # type: ignore[arg-type]
        with self.assertRaises(flame3d.FlameError):
            f.default_camera(0.0)

    def test_mesh_vertex_count(self) -> None:
        f = self.flame
        self.assertEqual(len(f.mesh()), 0)
        run_seconds(f, 2.0)
        n = f.particle_count
        self.assertGreater(n, 0)
        for k in (int(f.params["render.triangles"]), 5):
            f.params["render.triangles"] = k
            for cam in (front_camera(), f.default_camera(1.0), None):
                verts = f.mesh(cam)
                self.assertEqual(len(verts), n * k * 3, f"K={k}")
        verts = f.mesh(front_camera())
        if self.use_numpy:
            import numpy as np

            self.assertEqual((verts.shape[1], verts.dtype), (6, np.float32))
        else:
            self.assertIsInstance(verts, list)
            self.assertTrue(all(len(v) == 6 for v in verts))
        rows = as_tuples(verts)
        self.assertTrue(all(math.isfinite(c) for v in rows for c in v))
        self.assertTrue(any(any(v[3:]) for v in rows), "fan centres carry colour")

    def test_save_png(self) -> None:
        f = self.flame
        run_seconds(f, 2.0)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "candle.png"
            f.save_png(path, 48, 32)
            data = path.read_bytes()
        self.assertEqual(data[:8], b"\x89PNG\r\n\x1a\n")
        chunks = png_chunks(data)
        self.assertEqual(chunks[0][0], b"IHDR")
        self.assertEqual(chunks[-1][0], b"IEND")
        width, height, depth, colour, comp, filt, interlace = struct.unpack(">IIBBBBB", chunks[0][1])
        self.assertEqual((width, height), (48, 32))
        self.assertEqual((depth, colour, comp, filt, interlace), (8, 6, 0, 0, 0))
        raw = zlib.decompress(b"".join(body for kind, body in chunks if kind == b"IDAT"))
        self.assertEqual(len(raw), 32 * (1 + 48 * 4))
        w, h, pixels = flame3d.read_png(data)
        self.assertEqual((w, h), (48, 32))
        self.assertEqual(pixels, pixel_bytes(f.render(48, 32)))

    # -- lifetime

    def test_context_manager_and_use_after_close(self) -> None:
        with flame3d.Flame("candle", seed=1) as f:
            f.step(DT)
            self.assertFalse(f.closed)
        self.assertTrue(f.closed)
        self.assertIn("closed", repr(f))
        calls = [
            lambda: f.step(DT),
            f.reset,
            lambda: f.render(8, 8),
            lambda: f.render(8, 8, front_camera()),
            f.particles,
            f.stats,
            f.mesh,
            lambda: f.particle_count,
            lambda: f.time,
            lambda: f.params["buoyancy.k"],
            lambda: f.params.__setitem__("buoyancy.k", 1.0),
            lambda: f.default_camera(1.0),
            lambda: f.save_png(os.devnull, 8, 8),
        ]
        for call in calls:
            with self.assertRaises(flame3d.FlameClosedError) as cm:
                call()
            self.assertIsInstance(cm.exception, flame3d.FlameError)
            self.assertIn("closed", str(cm.exception))
        f.close()  # idempotent
        with self.assertRaises(flame3d.FlameClosedError):
            with f:
                pass

    def test_repr(self) -> None:
        self.assertIn("candle", repr(self.flame))

    def test_not_copyable(self) -> None:
        import copy
        import pickle

        for action in (copy.copy, copy.deepcopy, pickle.dumps):
            with self.assertRaises(TypeError):
                action(self.flame)


class FlamePlainPythonTest(FlameBehaviour, unittest.TestCase):
    """The fallback path: bytearray and lists, numpy or not."""

    use_numpy = False


@unittest.skipUnless(HAVE_NUMPY, "numpy is not installed")
class FlameNumpyTest(FlameBehaviour, unittest.TestCase):
    """The numpy path: arrays filled in place by the library."""

    use_numpy = True


class PngTest(unittest.TestCase):
    def test_roundtrip(self) -> None:
        pixels = bytes(range(256)) * 3  # 192 RGBA pixels
        data = flame3d.encode_png(pixels, 16, 12)
        self.assertEqual(flame3d.read_png(data), (16, 12, pixels))
        strided = b"".join(pixels[y * 64 : (y + 1) * 64] + b"\xff" * 8 for y in range(12))
        self.assertEqual(flame3d.encode_png(strided, 16, 12, stride=72), data)
        with self.assertRaises(ValueError):
            flame3d.encode_png(pixels, 16, 13)



class SceneEffectsTest(unittest.TestCase):
    """Scene text and files, effects, the transform, the float image (0.2)."""

    def test_scene_text_and_file(self) -> None:
        text = 'base = "candle"\neffects = ["buoyancy"]\n[params]\nbuoyancy.k = 2.5\n'
        with flame3d.Flame(scene=text, seed=3) as f:
            self.assertEqual(f.params["buoyancy.k"], 2.5)
            self.assertEqual(f.effects, flame3d.EFFECT_BUOYANCY)
            f.step(DT)
            h = f.state_hash()
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "s.toml")
            with open(path, "w", encoding="utf-8") as out:
                out.write(text)
            with flame3d.Flame(scene_file=path, seed=3) as f:
                f.step(DT)
                self.assertEqual(f.state_hash(), h)

    def test_bad_scene(self) -> None:
        with self.assertRaises(flame3d.FlameError) as e:
            flame3d.Flame(scene='name = "x"\nbogus = 1\n')
        self.assertEqual(e.exception.code, flame3d.Result.PARSE)
        self.assertIn("line 2, column 1", str(e.exception))
        with self.assertRaises(TypeError):
            flame3d.Flame(scene="", scene_file="x.toml")

    def test_effects(self) -> None:
        with flame3d.Flame(seed=1) as f:
            f.effects = flame3d.EFFECT_BUOYANCY
            f.step(1.0)
            st = f.stats()
            self.assertEqual(f.effects, flame3d.EFFECT_BUOYANCY)
            with self.assertRaises(flame3d.FlameError):
                f.effects = 0x80
            self.assertEqual(f.effects, flame3d.EFFECT_BUOYANCY)
            self.assertGreater(st.particles, 0)

    def test_threads(self) -> None:
        hashes = []
        for n in (1, 2, 3):
            with flame3d.Flame(preset="wall", seed=4) as f:
                self.assertEqual(f.threads, 1)
                f.threads = n
                self.assertEqual(f.threads, n)
                f.step(0.25)
                hashes.append(f.state_hash())
        self.assertEqual(len(set(hashes)), 1)
        with flame3d.Flame() as f:
            f.threads = 2
            for bad in (0, 65):
                with self.assertRaises(flame3d.FlameError) as e:
                    f.threads = bad
                self.assertIn("threads = %d" % bad, str(e.exception))
            with self.assertRaises(TypeError):
                f.threads = 1.5  # type: ignore[assignment]
            self.assertEqual(f.threads, 2)
            self.assertEqual(f.thread_spin, 360e-6)
            f.thread_spin = 0.01
            self.assertEqual(f.thread_spin, 0.01)
            for bad_spin in (-1.0, 1.5, float("nan")):
                with self.assertRaises(flame3d.FlameError) as e:
                    f.thread_spin = bad_spin
                self.assertIn("seconds", str(e.exception))
            self.assertEqual(f.thread_spin, 0.01)
            f.step(0.1)

    def test_transform_moves_particles(self) -> None:
        with flame3d.Flame(seed=2) as a, flame3d.Flame(seed=2) as b:
            b.set_transform([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 5, 0, 0, 1])
            a.step(0.5)
            b.step(0.5)
            pa, _ = a.particles()
            pb, _ = b.particles()
            xa = [float(p[0]) for p in as_tuples(pa)]
            xb = [float(p[0]) for p in as_tuples(pb)]
            self.assertEqual(len(xa), len(xb))
            for u, v in zip(xa, xb):
                self.assertAlmostEqual(v, u + 5.0, places=4)
            with self.assertRaises(flame3d.FlameError):
                b.set_transform([0.0] * 16)
            b.set_transform(None)

    def test_render_float(self) -> None:
        with flame3d.Flame(seed=1) as f:
            for _ in range(24):
                f.step(DT)
            img8 = f.render(32, 32)
            imgf = f.render_float(32, 32)
            flat8 = bytes(img8.tobytes() if hasattr(img8, "tobytes") else img8)
            flatf = list(imgf.reshape(-1) if hasattr(imgf, "reshape") else imgf)
            self.assertEqual(len(flatf), 32 * 32 * 4)
            for b8, v in zip(flat8, flatf):
                self.assertEqual(b8, int(min(max(float(v), 0.0), 1.0) * 255.0 + 0.5))
            self.assertGreater(max(float(v) for v in flatf), 1.0)


if __name__ == "__main__":
    unittest.main()
