/*
 * The parameter table through the C API (include/flame3d.h, "Parameters"):
 * stable ids and names, bounds and defaults, and the refusal of every value
 * outside the bounds, NaN, infinite, non-integer where an integer is due, or
 * breaking a min <= max pair, with the old value kept and the parameter named.
 */
#include <float.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "flame3d.h"

/* The parameters as include/flame3d.h documents them. */
typedef struct doc_param {
    const char *name;
    int32_t id;
    double min_value, max_value;
    int integer;
} doc_param;

static const doc_param doc[] = {
    {"sim.max_substep", FLAME_PARAM_SIM_MAX_SUBSTEP, 1e-6, 1.0, 0},
    {"particle.lifetime", FLAME_PARAM_PARTICLE_LIFETIME, 1e-3, 3600.0, 0},
    {"emit.rate", FLAME_PARAM_EMIT_RATE, 0.0, 1e7, 0},
    {"emit.grid", FLAME_PARAM_EMIT_GRID, 1.0, 1024.0, 1},
    {"emit.size", FLAME_PARAM_EMIT_SIZE, 0.0, 1e4, 0},
    {"emit.jitter", FLAME_PARAM_EMIT_JITTER, 0.0, 1.0, 0},
    {"buoyancy.k", FLAME_PARAM_BUOYANCY_K, -1e4, 1e4, 0},
    {"temperature.max", FLAME_PARAM_TEMPERATURE_MAX, 0.0, 1e6, 0},
    {"temperature.curve", FLAME_PARAM_TEMPERATURE_CURVE, 0.0, 1.0, 1},
    {"interaction.k", FLAME_PARAM_INTERACTION_K, -1e3, 1e3, 0},
    {"vortex.count", FLAME_PARAM_VORTEX_COUNT, 0.0, 4096.0, 1},
    {"vortex.radius_min", FLAME_PARAM_VORTEX_RADIUS_MIN, 1e-4, 1e4, 0},
    {"vortex.radius_max", FLAME_PARAM_VORTEX_RADIUS_MAX, 1e-4, 1e4, 0},
    {"vortex.core_ratio", FLAME_PARAM_VORTEX_CORE_RATIO, 0.01, 0.99, 0},
    {"vortex.speed_min", FLAME_PARAM_VORTEX_SPEED_MIN, 0.0, 1e4, 0},
    {"vortex.speed_max", FLAME_PARAM_VORTEX_SPEED_MAX, 0.0, 1e4, 0},
    {"vortex.lifetime_min", FLAME_PARAM_VORTEX_LIFETIME_MIN, 1e-3, 1e6, 0},
    {"vortex.lifetime_max", FLAME_PARAM_VORTEX_LIFETIME_MAX, 1e-3, 1e6, 0},
    {"color.r", FLAME_PARAM_COLOR_R, 0.0, 1e3, 0},
    {"color.g", FLAME_PARAM_COLOR_G, 0.0, 1e3, 0},
    {"color.b", FLAME_PARAM_COLOR_B, 0.0, 1e3, 0},
    {"color.threshold", FLAME_PARAM_COLOR_THRESHOLD, 1e-9, 1e6, 0},
    {"render.radius", FLAME_PARAM_RENDER_RADIUS, 1e-6, 1e4, 0},
    {"render.triangles", FLAME_PARAM_RENDER_TRIANGLES, 3.0, 64.0, 1},
    {"particle.lifetime_jitter", FLAME_PARAM_PARTICLE_LIFETIME_JITTER, 0.0, 1.0, 0},
    {"wind.x", FLAME_PARAM_WIND_X, -1e4, 1e4, 0},
    {"wind.y", FLAME_PARAM_WIND_Y, -1e4, 1e4, 0},
    {"wind.z", FLAME_PARAM_WIND_Z, -1e4, 1e4, 0},
    {"vortex.drift", FLAME_PARAM_VORTEX_DRIFT, -1e4, 1e4, 0},
    {"fixed.speed_scale", FLAME_PARAM_FIXED_SPEED_SCALE, 0.0, 1e3, 0},
    {"render.accumulate", FLAME_PARAM_RENDER_ACCUMULATE, 0.0, 1.0, 1},
    {"sim.integrator", FLAME_PARAM_SIM_INTEGRATOR, 0.0, 2.0, 1},
    {"interaction.theta", FLAME_PARAM_INTERACTION_THETA, 0.0, 2.0, 0},
    {"render.samples", FLAME_PARAM_RENDER_SAMPLES, 1.0, 16.0, 1},
};
#define DOC_COUNT ((int32_t)(sizeof doc / sizeof doc[0]))

/* The pairs (lower, upper) that must keep lower <= upper. */
static const int32_t pairs[][2] = {
    {FLAME_PARAM_VORTEX_RADIUS_MIN, FLAME_PARAM_VORTEX_RADIUS_MAX},
    {FLAME_PARAM_VORTEX_SPEED_MIN, FLAME_PARAM_VORTEX_SPEED_MAX},
    {FLAME_PARAM_VORTEX_LIFETIME_MIN, FLAME_PARAM_VORTEX_LIFETIME_MAX},
};
#define PAIR_COUNT ((int)(sizeof pairs / sizeof pairs[0]))

/* ---- helpers ------------------------------------------------------------ */

static void assert_contains(const char *haystack, const char *needle) {
    assert_non_null(haystack);
    if (!strstr(haystack, needle)) {
        print_error("\"%s\" does not contain \"%s\"\n", haystack, needle);
        fail();
    }
}

static flame_t *make_flame(const char *preset, uint32_t max_particles) {
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.preset = preset;
    cfg.max_particles = max_particles;
    flame_t *f = NULL;
    assert_int_equal(flame_create(&cfg, &f), FLAME_OK);
    assert_non_null(f);
    return f;
}

typedef struct info {
    const char *name;
    double min_value, max_value, default_value;
} info;

static info param_info(int32_t p) {
    info i = {NULL, NAN, NAN, NAN};
    assert_int_equal(flame_param_info(p, &i.name, &i.min_value, &i.max_value, &i.default_value),
                     FLAME_OK);
    assert_non_null(i.name);
    return i;
}

static double get(const flame_t *f, int32_t p) {
    double v = NAN;
    assert_int_equal(flame_get_param(f, p, &v), FLAME_OK);
    return v;
}

static void set_ok(flame_t *f, int32_t p, double v) {
    const flame_result r = flame_set_param(f, p, v);
    if (r != FLAME_OK) {
        print_error("setting %s = %.17g: %s\n", param_info(p).name, v, flame_last_error(f));
        fail();
    }
    const double back = get(f, p);
    if (memcmp(&back, &v, sizeof v) != 0) {
        print_error("%s: set %.17g, read %.17g\n", param_info(p).name, v, back);
        fail();
    }
}

static int is_integer_param(int32_t p) {
    for (int32_t i = 0; i < DOC_COUNT; ++i)
        if (doc[i].id == p) return doc[i].integer;
    fail_msg("no documented parameter %d", p);
    return 0;
}

/* The partner of p in a min <= max pair: *lower is set when p is the lower. */
static int32_t partner(int32_t p, int *lower) {
    for (int i = 0; i < PAIR_COUNT; ++i) {
        if (pairs[i][0] == p) { *lower = 1; return pairs[i][1]; }
        if (pairs[i][1] == p) { *lower = 0; return pairs[i][0]; }
    }
    return -1;
}

/* Move p's pair partner to its far bound so that p may take any in-range value. */
static void make_room(flame_t *f, int32_t p) {
    int lower = 0;
    const int32_t q = partner(p, &lower);
    if (q < 0) return;
    const info qi = param_info(q);
    set_ok(f, q, lower ? qi.max_value : qi.min_value);
}

/* Set p = v is refused with FLAME_ERR_INVALID_ARGUMENT, every parameter kept,
   and the message names the parameter (and also, when given, another name). */
static void expect_refused(flame_t *f, int32_t p, double v, const char *also) {
    double before[64];
    const int32_t n = flame_param_count();
    for (int32_t i = 0; i < n; ++i) before[i] = get(f, i);
    const flame_result r = flame_set_param(f, p, v);
    if (r != FLAME_ERR_INVALID_ARGUMENT) {
        print_error("setting %s = %.17g gave %d, want FLAME_ERR_INVALID_ARGUMENT\n",
                    param_info(p).name, v, (int)r);
        fail();
    }
    assert_contains(flame_last_error(f), param_info(p).name);
    if (also) assert_contains(flame_last_error(f), also);
    for (int32_t i = 0; i < n; ++i) {
        const double now = get(f, i);
        assert_memory_equal(&now, &before[i], sizeof now);
    }
}

/* ---- the table ---------------------------------------------------------- */

static void test_count_and_info(void **state) {
    (void)state;
    const int32_t n = flame_param_count();
    assert_int_equal(n, 34);
    assert_int_equal(n, DOC_COUNT);
    assert_int_equal(n, FLAME_PARAM_RENDER_SAMPLES + 1);
    for (int32_t p = 0; p < n; ++p) {
        const info i = param_info(p);
        assert_true(i.name[0] != '\0');
        for (int32_t q = 0; q < p; ++q) assert_string_not_equal(i.name, param_info(q).name);
        assert_true(isfinite(i.min_value) && isfinite(i.max_value) && isfinite(i.default_value));
        assert_true(i.min_value <= i.default_value);
        assert_true(i.default_value <= i.max_value);
        assert_true(i.min_value < i.max_value);
        if (is_integer_param(p)) {
            assert_true(i.min_value == floor(i.min_value));
            assert_true(i.max_value == floor(i.max_value));
            assert_true(i.default_value == floor(i.default_value));
        }
        int32_t id = -1;
        assert_int_equal(flame_param_find(i.name, &id), FLAME_OK);
        assert_int_equal(id, p);
        /* Names are static, and every output may be NULL. */
        const char *name2 = NULL;
        assert_int_equal(flame_param_info(p, &name2, NULL, NULL, NULL), FLAME_OK);
        assert_ptr_equal(name2, i.name);
        assert_int_equal(flame_param_info(p, NULL, NULL, NULL, NULL), FLAME_OK);
        double lo = NAN;
        assert_int_equal(flame_param_info(p, NULL, &lo, NULL, NULL), FLAME_OK);
        assert_true(lo == i.min_value);
    }
    /* The pairs' defaults keep min <= max. */
    for (int k = 0; k < PAIR_COUNT; ++k)
        assert_true(param_info(pairs[k][0]).default_value <= param_info(pairs[k][1]).default_value);
}

static void test_documented_names(void **state) {
    (void)state;
    for (int32_t k = 0; k < DOC_COUNT; ++k) {
        int32_t id = -1;
        const flame_result r = flame_param_find(doc[k].name, &id);
        if (r != FLAME_OK) fail_msg("\"%s\" not found: %s", doc[k].name, flame_last_error(NULL));
        assert_int_equal(id, doc[k].id);
        const info i = param_info(id);
        assert_string_equal(i.name, doc[k].name);
        if (i.min_value != doc[k].min_value || i.max_value != doc[k].max_value)
            fail_msg("%s: bounds [%.17g, %.17g], the header says [%.17g, %.17g]", i.name,
                     i.min_value, i.max_value, doc[k].min_value, doc[k].max_value);
    }
    /* The enum values are stable. */
    assert_int_equal(FLAME_PARAM_SIM_MAX_SUBSTEP, 0);
    assert_int_equal(FLAME_PARAM_EMIT_GRID, 3);
    assert_int_equal(FLAME_PARAM_VORTEX_COUNT, 10);
    assert_int_equal(FLAME_PARAM_COLOR_THRESHOLD, 21);
    assert_int_equal(FLAME_PARAM_RENDER_TRIANGLES, 23);
    assert_int_equal(FLAME_PARAM_PARTICLE_LIFETIME_JITTER, 24);
    /* The defaults the header gives (the candle's). */
    assert_true(param_info(FLAME_PARAM_SIM_MAX_SUBSTEP).default_value == 1.0 / 24.0);
    assert_true(param_info(FLAME_PARAM_PARTICLE_LIFETIME).default_value == 10.0 / 24.0);
    assert_true(param_info(FLAME_PARAM_EMIT_RATE).default_value == 192.0);
    assert_true(param_info(FLAME_PARAM_PARTICLE_LIFETIME_JITTER).default_value == 0.5);
}

static void test_find_errors(void **state) {
    (void)state;
    const char *unknown[] = {"", "nope", "emit", "emit.rate ", " emit.rate", "EMIT.RATE",
                             "emit.rate.x", "vortex.", "buoyancy_k"};
    for (size_t i = 0; i < sizeof unknown / sizeof unknown[0]; ++i) {
        int32_t id = 77;
        assert_int_equal(flame_param_find(unknown[i], &id), FLAME_ERR_NOT_FOUND);
        assert_int_equal(id, 77);
        if (unknown[i][0]) assert_contains(flame_last_error(NULL), unknown[i]);
    }
    int32_t id = 77;
    assert_int_equal(flame_param_find(NULL, &id), FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(id, 77);
    assert_contains(flame_last_error(NULL), "name");
    assert_int_equal(flame_param_find("emit.rate", NULL), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(NULL), "param");
    assert_int_equal(flame_param_find(NULL, NULL), FLAME_ERR_INVALID_ARGUMENT);
}

static void test_info_refusals(void **state) {
    (void)state;
    const int32_t bad[] = {-1, flame_param_count(), flame_param_count() + 1, INT32_MIN, INT32_MAX,
                           FLAME_PARAM_FORCE32};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        const char *name = "untouched";
        double lo = 1.5, hi = 2.5, def = 3.5;
        assert_int_equal(flame_param_info(bad[i], &name, &lo, &hi, &def),
                         FLAME_ERR_INVALID_ARGUMENT);
        assert_string_equal(name, "untouched");
        assert_true(lo == 1.5 && hi == 2.5 && def == 3.5);
        assert_contains(flame_last_error(NULL), "param");
        assert_int_equal(flame_param_info(bad[i], NULL, NULL, NULL, NULL),
                         FLAME_ERR_INVALID_ARGUMENT);
    }
}

static void test_set_get_refusals(void **state) {
    (void)state;
    double v = 0.0;
    assert_int_equal(flame_set_param(NULL, FLAME_PARAM_EMIT_RATE, 10.0),
                     FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(flame_get_param(NULL, FLAME_PARAM_EMIT_RATE, &v), FLAME_ERR_INVALID_ARGUMENT);
    flame_t *f = make_flame(NULL, 1024);
    const int32_t bad[] = {-1, flame_param_count(), INT32_MIN, INT32_MAX, FLAME_PARAM_FORCE32};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        assert_int_equal(flame_set_param(f, bad[i], 0.0), FLAME_ERR_INVALID_ARGUMENT);
        assert_contains(flame_last_error(f), "param");
        v = 1.5;
        assert_int_equal(flame_get_param(f, bad[i], &v), FLAME_ERR_INVALID_ARGUMENT);
        assert_contains(flame_last_error(f), "param");
        assert_true(v == 1.5);
    }
    assert_int_equal(flame_get_param(f, FLAME_PARAM_EMIT_RATE, NULL), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(f), "value");
    flame_destroy(f);
}

static void test_defaults(void **state) {
    (void)state;
    /* A fresh candle has the listed defaults. */
    flame_t *f = make_flame("candle", 1024);
    flame_t *g = make_flame(NULL, 1024);
    for (int32_t p = 0; p < flame_param_count(); ++p) {
        const info i = param_info(p);
        assert_true(get(f, p) == i.default_value);
        assert_true(get(g, p) == i.default_value);
    }
    flame_destroy(f);
    flame_destroy(g);
    /* Every preset starts inside the bounds, its pairs ordered. */
    for (int32_t k = 0; k < flame_preset_count(); ++k) {
        f = make_flame(flame_preset_name(k), 1024);
        for (int32_t p = 0; p < flame_param_count(); ++p) {
            const info i = param_info(p);
            const double v = get(f, p);
            assert_true(v >= i.min_value && v <= i.max_value);
            if (is_integer_param(p)) assert_true(v == floor(v));
        }
        for (int j = 0; j < PAIR_COUNT; ++j)
            assert_true(get(f, pairs[j][0]) <= get(f, pairs[j][1]));
        flame_destroy(f);
    }
    /* The bonfire is not the candle. */
    f = make_flame("bonfire", 1024);
    assert_true(get(f, FLAME_PARAM_EMIT_RATE) != param_info(FLAME_PARAM_EMIT_RATE).default_value);
    flame_destroy(f);
}

/* ---- values ------------------------------------------------------------- */

static void test_out_of_range(void **state) {
    (void)state;
    for (int32_t p = 0; p < flame_param_count(); ++p) {
        flame_t *f = make_flame("candle", 1024);
        const info i = param_info(p);
        const double below[] = {i.min_value - fmax(1.0, fabs(i.min_value)) * 1e-3,
                                nextafter(i.min_value, -INFINITY), -DBL_MAX, -INFINITY};
        const double above[] = {i.max_value + fmax(1.0, fabs(i.max_value)) * 1e-3,
                                nextafter(i.max_value, INFINITY), DBL_MAX, INFINITY};
        for (size_t k = 0; k < 4; ++k) {
            expect_refused(f, p, below[k], NULL);
            expect_refused(f, p, above[k], NULL);
        }
        expect_refused(f, p, NAN, NULL);
        expect_refused(f, p, -NAN, NULL);
        /* The value is still the default. */
        assert_true(get(f, p) == i.default_value);
        flame_destroy(f);
    }
}

static void test_bounds_accepted(void **state) {
    (void)state;
    for (int32_t p = 0; p < flame_param_count(); ++p) {
        flame_t *f = make_flame("candle", 1024);
        const info i = param_info(p);
        int lower = 0;
        const int paired = partner(p, &lower) >= 0;
        make_room(f, p);
        if (!paired || lower) {
            set_ok(f, p, i.min_value);
            set_ok(f, p, i.max_value);
        } else {
            set_ok(f, p, i.max_value);
            set_ok(f, p, i.min_value);
        }
        /* A short step and a render go on working at a bound. */
        flame_camera cam;
        uint8_t img[8 * 8 * 4];
        assert_int_equal(flame_step(f, 1e-3), FLAME_OK);
        assert_int_equal(flame_default_camera(f, 1.0f, &cam), FLAME_OK);
        assert_int_equal(flame_render_rgba(f, &cam, img, 8, 8, 32), FLAME_OK);
        flame_destroy(f);
    }
}

static void test_pairs(void **state) {
    (void)state;
    for (int k = 0; k < PAIR_COUNT; ++k) {
        flame_t *f = make_flame("candle", 1024);
        const int32_t lo = pairs[k][0], hi = pairs[k][1];
        const char *lo_name = param_info(lo).name, *hi_name = param_info(hi).name;
        const double lo_v = get(f, lo), hi_v = get(f, hi);
        assert_true(lo_v < hi_v);
        /* A min above the current max, or a max below the current min: refused,
           the message naming both. */
        expect_refused(f, lo, nextafter(hi_v, INFINITY), hi_name);
        expect_refused(f, lo, hi_v * 2.0 + 1.0, hi_name);
        expect_refused(f, lo, param_info(lo).max_value, hi_name);
        expect_refused(f, hi, nextafter(lo_v, -INFINITY), lo_name);
        expect_refused(f, hi, param_info(hi).min_value, lo_name);
        /* min == max is allowed, from either side. */
        set_ok(f, lo, hi_v);
        expect_refused(f, hi, nextafter(hi_v, -INFINITY), lo_name);
        set_ok(f, lo, lo_v);
        set_ok(f, hi, lo_v);
        expect_refused(f, lo, nextafter(lo_v, INFINITY), hi_name);
        /* The order that works: raise the max first, then the min. */
        set_ok(f, hi, 2.0 * hi_v);
        set_ok(f, lo, 1.5 * hi_v);
        /* A step draws vortices from the new ranges without complaint. */
        assert_int_equal(flame_step(f, 1.0 / 24.0), FLAME_OK);
        flame_destroy(f);
    }
}

static void test_integers(void **state) {
    (void)state;
    for (int32_t p = 0; p < flame_param_count(); ++p) {
        flame_t *f = make_flame("candle", 1024);
        const info i = param_info(p);
        if (is_integer_param(p)) {
            /* 2.5-style values, and the nearest doubles to an integer bound. */
            const double bad[] = {i.min_value + 0.5, i.max_value - 0.5,
                                  nextafter(i.min_value, INFINITY),
                                  nextafter(i.max_value, -INFINITY),
                                  (i.min_value + i.max_value) / 2 + 0.25};
            for (size_t k = 0; k < sizeof bad / sizeof bad[0]; ++k)
                expect_refused(f, p, bad[k], "integer");
            /* Integers in range are taken. */
            const double stride = fmax(1.0, floor((i.max_value - i.min_value) / 7.0));
            for (double v = i.min_value; v <= i.max_value; v += stride) set_ok(f, p, v);
            set_ok(f, p, i.max_value);
        } else {
            /* Non-integer parameters take fractions. */
            make_room(f, p);
            set_ok(f, p, i.min_value + (i.max_value - i.min_value) * 0.3 + 1e-7);
        }
        flame_destroy(f);
    }
    /* The integer parameters are exactly the seven the header marks. */
    int n = 0;
    for (int32_t k = 0; k < DOC_COUNT; ++k) n += doc[k].integer;
    assert_int_equal(n, 7);
}

static void test_roundtrip(void **state) {
    (void)state;
    const double fractions[] = {0.0, 1.0, 0.1234567890123, 0.5, 0.987654321, 1.0 / 3.0};
    for (int32_t p = 0; p < flame_param_count(); ++p) {
        flame_t *f = make_flame("candle", 1024);
        const info i = param_info(p);
        make_room(f, p);
        for (size_t k = 0; k < sizeof fractions / sizeof fractions[0]; ++k) {
            double v = i.min_value + (i.max_value - i.min_value) * fractions[k];
            if (v > i.max_value) v = i.max_value;
            if (is_integer_param(p)) v = floor(v);
            set_ok(f, p, v); /* compares the value read back bit for bit */
        }
        if (!is_integer_param(p)) {
            set_ok(f, p, nextafter(i.min_value, INFINITY));
            set_ok(f, p, nextafter(i.max_value, -INFINITY));
        }
        /* Back to the default. */
        set_ok(f, p, i.default_value);
        flame_destroy(f);
    }
}

static void assert_particles_finite(const flame_t *f) {
    uint32_t n = 0;
    assert_int_equal(flame_get_particles(f, NULL, NULL, 0, &n), FLAME_OK);
    float *pos = malloc(sizeof(float) * 3 * (n + 1u)), *temp = malloc(sizeof(float) * (n + 1u));
    assert_non_null(pos);
    assert_non_null(temp);
    uint32_t m = 0;
    assert_int_equal(flame_get_particles(f, pos, temp, n, &m), FLAME_OK);
    assert_int_equal(m, n);
    for (uint32_t k = 0; k < n; ++k) {
        if (!(isfinite(pos[3 * k]) && isfinite(pos[3 * k + 1]) && isfinite(pos[3 * k + 2]) &&
              isfinite(temp[k])))
            fail_msg("particle %u of %u: (%g, %g, %g), e = %g", k, n, (double)pos[3 * k],
                     (double)pos[3 * k + 1], (double)pos[3 * k + 2], (double)temp[k]);
    }
    free(pos);
    free(temp);
}

static void render_64(flame_t *f) {
    flame_camera cam;
    static uint8_t img[64 * 64 * 4];
    assert_int_equal(flame_default_camera(f, 1.0f, &cam), FLAME_OK);
    assert_int_equal(flame_render_rgba(f, &cam, img, 64, 64, 64 * 4), FLAME_OK);
    uint32_t n = 0;
    assert_int_equal(flame_build_mesh(f, &cam, NULL, 0, &n), FLAME_OK);
}

static void test_all_min_then_all_max(void **state) {
    (void)state;
    flame_t *f = make_flame("candle", 4096);
    const int32_t n = flame_param_count();
    /* All at their minimum: in id order every lower bound of a pair comes first. */
    for (int32_t p = 0; p < n; ++p) set_ok(f, p, param_info(p).min_value);
    /* sim.max_substep = 1e-6: a 1/24 s step is ~41667 substeps (no particles
       are born at emit.rate = 0, so they are cheap). */
    for (int k = 0; k < 10; ++k) assert_int_equal(flame_step(f, 1.0 / 24.0), FLAME_OK);
    flame_stats s;
    memset(&s, 0, sizeof s);
    s.struct_size = sizeof s;
    assert_int_equal(flame_get_stats(f, &s), FLAME_OK);
    assert_true(s.steps >= 10u * 41666u);
    assert_particles_finite(f);
    render_64(f);

    /* All at their maximum: in reverse id order every upper bound comes first.
       emit.rate = 1e7 and vortex.count = 4096 with 4096 particles: one short step. */
    for (int32_t p = n - 1; p >= 0; --p) set_ok(f, p, param_info(p).max_value);
    assert_int_equal(flame_step(f, 1e-3), FLAME_OK);
    assert_int_equal(flame_get_stats(f, &s), FLAME_OK);
    assert_true(s.particles > 0);
    assert_true(s.dropped > 0); /* 1e4 births, room for 4096 */
    assert_true(s.vortices >= 4096u);
    assert_particles_finite(f);
    render_64(f);
    flame_destroy(f);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_count_and_info),
        cmocka_unit_test(test_documented_names),
        cmocka_unit_test(test_find_errors),
        cmocka_unit_test(test_info_refusals),
        cmocka_unit_test(test_set_get_refusals),
        cmocka_unit_test(test_defaults),
        cmocka_unit_test(test_out_of_range),
        cmocka_unit_test(test_bounds_accepted),
        cmocka_unit_test(test_pairs),
        cmocka_unit_test(test_integers),
        cmocka_unit_test(test_roundtrip),
        cmocka_unit_test(test_all_min_then_all_max),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
