/*
 * The property test of docs/hard-cases.md: 10,000 random scenes drawn within
 * the parameter bounds (flame_param_info), each stepped briefly and rendered
 * at 16 x 16. For every scene:
 *   - every position and temperature is finite, 0 <= e <= e_max;
 *   - every particle lies inside the box the model bounds: the speed of a
 *     particle is at most
 *         V = sum of the fixed vortices' peak speeds (times fixed.speed_scale
 *             where that parameter exists)
 *           + vortex.count * vortex.speed_max   (each vortex's speed is at most
 *             its v(0), and |w| <= v(t) everywhere: test_hard_internals.cpp)
 *           + |buoyancy.k| * temperature.max    (e(t) <= e_max on both curves)
 *           + |interaction.k| * (N - 1)         (N - 1 unit vectors, N <= capacity;
 *             Barnes-Hut's factor of docs/hard-cases.md is 1 up to 512
 *             particles, one group without a local expansion)
 *           + |wind|                            (where wind.* exist),
 *     so after t seconds a particle is within V t of where it was born, and it
 *     was born on the emitter's square (size x size, horizontal, centred on the
 *     emitter);
 *   - the counters agree (particles, emitted >= particles + dropped);
 *   - the image: every pixel written, alpha = max(R, G, B) (a NaN in the float
 *     accumulation is a float-cast-overflow that the sanitizer build reports);
 *     the mesh finite.
 * Parameters take their minimum or maximum often, so corners are covered;
 * the work of each scene is kept tiny (capacity <= 64, at most 8 substeps a
 * call, vortex.count at 4096 only now and then).
 *
 * FLAME_PROPERTY_SCENES (environment) changes the number of scenes;
 * FLAME_PROPERTY_FIRST the first scene index (to replay one that failed).
 */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "flame3d.h"

/* What the public API does not tell about the presets (src/presets.cpp): the
   emitter's centre and the sum of the fixed (updraft) vortices' peak speeds.
   The number of fixed vortices is checked against flame_stats.vortices, so a
   change of the presets shows here. */
typedef struct preset_facts {
    const char *name;
    double centre[3];
    uint32_t fixed_count;
    double fixed_speed_sum;
} preset_facts;

static const preset_facts presets[] = {
    {"candle", {0, 0, 0}, 8, 8 * 1.2},
    {"bonfire", {0, 0, 0}, 12, 12 * 1.8},
};

/* splitmix64: a small, well-mixed generator; scene i uses seed i. */
static uint64_t next(uint64_t *s) {
    uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}
static double unit(uint64_t *s) { return (double)(next(s) >> 11) * 0x1p-53; }

static int32_t find(const char *name) {
    int32_t id = -1;
    return flame_param_find(name, &id) == FLAME_OK ? id : -1;
}

static double get(const flame_t *f, int32_t p) {
    double v = NAN;
    assert_int_equal(flame_get_param(f, p, &v), FLAME_OK);
    return v;
}

/* A value for parameter p: its minimum or maximum (1/4 each), its current
   value (1/8), else uniform or log-uniform in a sensible range within its
   bounds. Integers are rounded. */
static double draw(uint64_t *s, int32_t p, double cur, double lo, double hi, int integer) {
    const double u = unit(s);
    double v;
    if (u < 0.25) return lo;
    if (u < 0.5) return hi;
    if (u < 0.625) return cur;
    if (lo > 0 && hi / lo > 100 && unit(s) < 0.7)
        v = lo * pow(hi / lo, unit(s));
    else if (lo <= 0 && hi > 0 && unit(s) < 0.5) /* near zero, either sign if allowed */
        v = (lo < 0 && unit(s) < 0.5 ? -1 : 1) * pow(10.0, -3 + 6 * unit(s));
    else
        v = lo + (hi - lo) * unit(s);
    (void)p;
    if (v < lo) v = lo;
    if (v > hi) v = hi;
    if (integer) v = floor(v);
    return v;
}

typedef struct scene {
    int preset;
    uint32_t capacity;
    uint64_t seed;
} scene;

static int failures_printed = 0;

static void fail_scene(int index, const flame_t *f, const char *what) {
    if (failures_printed++ < 3) {
        print_error("scene %d (FLAME_PROPERTY_FIRST=%d FLAME_PROPERTY_SCENES=1 replays it): %s\n",
                    index, index, what);
        for (int32_t p = 0; p < flame_param_count(); ++p) {
            const char *name = NULL;
            flame_param_info(p, &name, NULL, NULL, NULL);
            print_error("  %s = %.17g\n", name, get(f, p));
        }
    }
    fail();
}

static void one_scene(int index, uint8_t *img, float *pos, float *temp, flame_vertex *mesh,
                      size_t mesh_cap) {
    uint64_t rs = (uint64_t)index * 0x2545f4914f6cdd1dull + 1;
    const int pi = (int)(next(&rs) % 2);
    const preset_facts *pf = &presets[pi];
    const uint64_t u = next(&rs);
    const uint32_t capacity = u % 8 == 0 ? 1 : 1 + (uint32_t)(u % 64);
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.preset = pf->name;
    cfg.seed = next(&rs);
    cfg.max_particles = capacity;
    flame_t *f = NULL;
    assert_int_equal(flame_create(&cfg, &f), FLAME_OK);

    /* Draw every parameter. Pairs: draw both, then set upper to its bound,
       the lower, then the upper. */
    const int32_t n = flame_param_count();
    const int32_t vcount = FLAME_PARAM_VORTEX_COUNT;
    for (int32_t p = 0; p < n; ++p) {
        const char *name = NULL;
        double lo, hi, def;
        assert_int_equal(flame_param_info(p, &name, &lo, &hi, &def), FLAME_OK);
        /* Integers: the ids known to be; another parameter that refuses a
           fraction is retried rounded below. */
        const int integer = p == FLAME_PARAM_EMIT_GRID || p == FLAME_PARAM_TEMPERATURE_CURVE ||
                            p == vcount || p == FLAME_PARAM_RENDER_TRIANGLES;
        if (p == FLAME_PARAM_VORTEX_RADIUS_MIN || p == FLAME_PARAM_VORTEX_SPEED_MIN ||
            p == FLAME_PARAM_VORTEX_LIFETIME_MIN)
            continue; /* with its upper partner */
        if (p == FLAME_PARAM_VORTEX_RADIUS_MAX || p == FLAME_PARAM_VORTEX_SPEED_MAX ||
            p == FLAME_PARAM_VORTEX_LIFETIME_MAX) {
            const int32_t q = p - 1; /* the lower is the id before: ..._MIN, ..._MAX */
            double a = draw(&rs, q, get(f, q), lo, hi, 0), b = draw(&rs, p, get(f, p), lo, hi, 0);
            if (a > b) {
                const double t = a;
                a = b;
                b = t;
            }
            assert_int_equal(flame_set_param(f, p, hi), FLAME_OK);
            assert_int_equal(flame_set_param(f, q, a), FLAME_OK);
            assert_int_equal(flame_set_param(f, p, b), FLAME_OK);
            continue;
        }
        double v = draw(&rs, p, get(f, p), lo, hi, integer);
        /* vortex.count: the work of a substep is capacity x count; the maximum
           now and then, else a few. */
        if (p == vcount) v = unit(&rs) < 0.05 ? hi : floor(unit(&rs) * 33);
        if (flame_set_param(f, p, v) != FLAME_OK && flame_set_param(f, p, floor(v)) != FLAME_OK)
            fail_msg("scene %d: %s = %.17g refused: %s", index, name, v, flame_last_error(f));
    }
    /* The vortices born from the current ranges: t = 0 again. */
    assert_int_equal(flame_reset(f), FLAME_OK);

    flame_stats st;
    memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    assert_int_equal(flame_get_stats(f, &st), FLAME_OK);
    const double vortex_count = get(f, vcount);
    if (st.vortices != pf->fixed_count + (uint32_t)vortex_count)
        fail_msg("%s has %u vortices with vortex.count %g: update preset_facts from presets.cpp",
                 pf->name, st.vortices, vortex_count);

    /* 1 to 3 calls of at most 8 substeps (or a tiny dt). */
    double h = get(f, FLAME_PARAM_SIM_MAX_SUBSTEP);
    if (vortex_count > 0) h = fmin(h, get(f, FLAME_PARAM_VORTEX_LIFETIME_MIN));
    const int calls = 1 + (int)(next(&rs) % 3);
    double total = 0;
    for (int c = 0; c < calls; ++c) {
        const double w = unit(&rs);
        const double dt = w < 0.1 ? 1e-9 : w < 0.15 ? 0.0 : h * (1 + floor(unit(&rs) * 8)) * w;
        if (flame_step(f, dt) != FLAME_OK) {
            char msg[512];
            snprintf(msg, sizeof msg, "step %.17g refused: %s", dt, flame_last_error(f));
            fail_scene(index, f, msg);
        }
        total += dt;
    }

    /* The speed bound and the box. */
    double fixed_scale = 1.0, wind = 0.0;
    const int32_t fs = find("fixed.speed_scale");
    if (fs >= 0) fixed_scale = get(f, fs);
    const char *winds[3] = {"wind.x", "wind.y", "wind.z"};
    for (int k = 0; k < 3; ++k) {
        const int32_t id = find(winds[k]);
        if (id >= 0) wind += get(f, id) * get(f, id);
    }
    wind = sqrt(wind);
    const double e_max = get(f, FLAME_PARAM_TEMPERATURE_MAX);
    const double V = pf->fixed_speed_sum * fixed_scale +
                     vortex_count * get(f, FLAME_PARAM_VORTEX_SPEED_MAX) +
                     fabs(get(f, FLAME_PARAM_BUOYANCY_K)) * e_max +
                     fabs(get(f, FLAME_PARAM_INTERACTION_K)) * (double)(capacity - 1) + wind;
    const double reach = V * total * (1 + 1e-9);
    const double half = 0.5 * get(f, FLAME_PARAM_EMIT_SIZE);
    const double box[3] = {half + reach, reach, half + reach};

    uint32_t count = 0;
    assert_int_equal(flame_get_particles(f, pos, temp, 64, &count), FLAME_OK);
    assert_int_equal(flame_get_stats(f, &st), FLAME_OK);
    if (count > capacity || st.particles != count || st.emitted < (uint64_t)count + st.dropped)
        fail_scene(index, f, "counters disagree");
    for (uint32_t i = 0; i < count; ++i) {
        for (int k = 0; k < 3; ++k) {
            const double x = (double)pos[3 * i + k], d = fabs(x - pf->centre[k]);
            /* Positions are floats: allow their rounding. */
            const double slack = 1e-6 * (box[k] + fabs(pf->centre[k])) + 1e-30;
            if (!isfinite(x) || d > box[k] + slack) {
                char msg[512];
                snprintf(msg, sizeof msg,
                         "particle %u of %u, coordinate %d = %.9g: outside the box %.9g "
                         "(V = %.9g, t = %.9g)", i, count, k, x, box[k], V, total);
                fail_scene(index, f, msg);
            }
        }
        if (!(isfinite(temp[i]) && temp[i] >= 0.0f && (double)temp[i] <= e_max * (1 + 1e-6))) {
            char msg[256];
            snprintf(msg, sizeof msg, "particle %u: e = %.9g, e_max = %.9g", i, (double)temp[i], e_max);
            fail_scene(index, f, msg);
        }
    }

    /* The image and the mesh, from the preset's camera or a random one. */
    flame_camera cam;
    assert_int_equal(flame_default_camera(f, 1.0f, &cam), FLAME_OK);
    if (unit(&rs) < 0.3) {
        const double a = 2 * M_PI * unit(&rs), r = 0.01 + 5 * unit(&rs);
        const float eye[3] = {(float)(r * cos(a)), (float)(2 * unit(&rs) - 0.5), (float)(r * sin(a))};
        const float target[3] = {0, (float)unit(&rs), 0}, up[3] = {0, 1, 0};
        const double fw = unit(&rs);
        const float fov = fw < 0.1 ? 1e-4f : fw > 0.9 ? 179.99f : (float)(1 + 170 * fw);
        const float zn = unit(&rs) < 0.2 ? 1e-20f : 0.01f;
        flame_camera c2;
        if (flame_camera_look_at(&c2, eye, target, up, fov, 1.0f, zn, 1e4f) == FLAME_OK) cam = c2;
    }
    for (size_t i = 0; i < 16 * 16 * 4; ++i) img[i] = (uint8_t)(i % 4 == 3 ? 0 : 1);
    if (flame_render_rgba(f, &cam, img, 16, 16, 64) != FLAME_OK) fail_scene(index, f, "render refused");
    for (int i = 0; i < 16 * 16; ++i) {
        const uint8_t *px = img + 4 * i;
        uint8_t m = px[0] > px[1] ? px[0] : px[1];
        m = m > px[2] ? m : px[2];
        if (px[3] != m) fail_scene(index, f, "a pixel with alpha != max(R, G, B)");
    }
    uint32_t nv = 0;
    assert_int_equal(flame_build_mesh(f, &cam, NULL, 0, &nv), FLAME_OK);
    if (nv <= mesh_cap) {
        uint32_t m = 0;
        assert_int_equal(flame_build_mesh(f, &cam, mesh, (uint32_t)mesh_cap, &m), FLAME_OK);
        for (uint32_t i = 0; i < m; ++i)
            for (int k = 0; k < 3; ++k)
                if (!(isfinite(mesh[i].position[k]) && isfinite(mesh[i].color[k]) &&
                      mesh[i].color[k] >= 0.0f))
                    fail_scene(index, f, "a mesh vertex is not finite");
    }
    flame_destroy(f);
}

static void test_random_scenes(void **state) {
    (void)state;
    int scenes = 10000, first = 0;
    const char *e = getenv("FLAME_PROPERTY_SCENES");
    if (e && *e) scenes = atoi(e);
    e = getenv("FLAME_PROPERTY_FIRST");
    if (e && *e) first = atoi(e);
    static uint8_t img[16 * 16 * 4];
    static float pos[3 * 64], temp[64];
    static flame_vertex mesh[64 * 64 * 3];
    for (int i = first; i < first + scenes; ++i)
        one_scene(i, img, pos, temp, mesh, sizeof mesh / sizeof mesh[0]);
    print_message("%d random scenes\n", scenes);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_random_scenes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
