/*
 * The C API's contract (include/flame3d.h): versions, results, creation,
 * stepping, state, the camera and the argument checks of every call. A failed
 * call must leave the flame (and every output it refuses) exactly as it was.
 */
#define _GNU_SOURCE /* dlvsym */
#include <dlfcn.h>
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

#define STEP (1.0 / 24.0)

/* ---- helpers ------------------------------------------------------------ */

static void assert_contains(const char *haystack, const char *needle) {
    assert_non_null(haystack);
    if (!strstr(haystack, needle)) {
        print_error("\"%s\" does not contain \"%s\"\n", haystack, needle);
        fail();
    }
}

static flame_t *make_flame(uint64_t seed, const char *preset) {
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.seed = seed;
    cfg.preset = preset;
    flame_t *f = NULL;
    assert_int_equal(flame_create(&cfg, &f), FLAME_OK);
    assert_non_null(f);
    return f;
}

static void step_n(flame_t *f, int n, double dt) {
    for (int i = 0; i < n; ++i) assert_int_equal(flame_step(f, dt), FLAME_OK);
}

static flame_stats get_stats(const flame_t *f) {
    flame_stats s;
    memset(&s, 0, sizeof s);
    s.struct_size = sizeof s;
    assert_int_equal(flame_get_stats(f, &s), FLAME_OK);
    return s;
}

/* Everything observable of a flame's state: counters and particles. */
typedef struct snapshot {
    flame_stats stats;
    uint32_t count;
    float *positions;
    float *temperatures;
} snapshot;

static snapshot snap(const flame_t *f) {
    snapshot s;
    s.stats = get_stats(f);
    assert_int_equal(flame_get_particles(f, NULL, NULL, 0, &s.count), FLAME_OK);
    s.positions = malloc(sizeof(float) * 3 * (s.count + 1u));
    s.temperatures = malloc(sizeof(float) * (s.count + 1u));
    assert_non_null(s.positions);
    assert_non_null(s.temperatures);
    uint32_t n = 0;
    assert_int_equal(flame_get_particles(f, s.positions, s.temperatures, s.count, &n), FLAME_OK);
    assert_int_equal(n, s.count);
    return s;
}

static void snap_free(snapshot *s) {
    free(s->positions);
    free(s->temperatures);
    s->positions = s->temperatures = NULL;
}

static void assert_snap_equal(const snapshot *a, const snapshot *b) {
    assert_memory_equal(&a->stats, &b->stats, sizeof a->stats);
    assert_int_equal(a->count, b->count);
    if (a->count) {
        assert_memory_equal(a->positions, b->positions, sizeof(float) * 3 * a->count);
        assert_memory_equal(a->temperatures, b->temperatures, sizeof(float) * a->count);
    }
}

/* The flame matches s exactly. */
static void assert_unchanged(const flame_t *f, const snapshot *s) {
    snapshot now = snap(f);
    assert_snap_equal(&now, s);
    snap_free(&now);
}

/* Step f and g n steps each; they must then be the same flame, with particles. */
static void assert_same_after(flame_t *f, flame_t *g, int n) {
    step_n(f, n, STEP);
    step_n(g, n, STEP);
    snapshot a = snap(f), b = snap(g);
    assert_true(a.count > 0);
    assert_snap_equal(&a, &b);
    snap_free(&a);
    snap_free(&b);
}

/* ---- version and results ------------------------------------------------ */

static void test_version(void **state) {
    (void)state;
    assert_int_equal(flame_version_number(), FLAME_VERSION_NUMBER);
    assert_int_equal(FLAME_VERSION_NUMBER, 400); /* 0.4.0 */
    char expect[64];
    snprintf(expect, sizeof expect, "%d.%d.%d", FLAME_VERSION_MAJOR, FLAME_VERSION_MINOR,
             FLAME_VERSION_PATCH);
    assert_non_null(flame_version_string());
    assert_string_equal(flame_version_string(), expect);
    /* Static: the same pointer every time. */
    assert_ptr_equal(flame_version_string(), flame_version_string());
}

static void test_result_strings(void **state) {
    (void)state;
    const flame_result codes[] = {FLAME_OK, FLAME_ERR_INVALID_ARGUMENT, FLAME_ERR_OUT_OF_MEMORY,
                                  FLAME_ERR_NOT_FOUND, FLAME_ERR_PARSE, FLAME_ERR_INTERNAL};
    const size_t n = sizeof codes / sizeof codes[0];
    /* The values are stable. */
    assert_int_equal(FLAME_OK, 0);
    assert_int_equal(FLAME_ERR_INVALID_ARGUMENT, 1);
    assert_int_equal(FLAME_ERR_OUT_OF_MEMORY, 2);
    assert_int_equal(FLAME_ERR_NOT_FOUND, 3);
    assert_int_equal(FLAME_ERR_PARSE, 4);
    assert_int_equal(FLAME_ERR_INTERNAL, 5);
    for (size_t i = 0; i < n; ++i) {
        const char *s = flame_result_string(codes[i]);
        assert_non_null(s);
        assert_true(s[0] != '\0');
        for (size_t j = 0; j < i; ++j) assert_string_not_equal(s, flame_result_string(codes[j]));
    }
    assert_string_equal(flame_result_string(FLAME_ERR_INVALID_ARGUMENT), "invalid argument");
    const flame_result unknown[] = {(flame_result)6, (flame_result)42, (flame_result)-1,
                                    FLAME_RESULT_FORCE32};
    for (size_t u = 0; u < sizeof unknown / sizeof unknown[0]; ++u) {
        const char *s = flame_result_string(unknown[u]);
        assert_non_null(s);
        assert_true(s[0] != '\0');
        for (size_t j = 0; j < n; ++j) assert_string_not_equal(s, flame_result_string(codes[j]));
    }
}

/* ---- creation ----------------------------------------------------------- */

static void test_config_init(void **state) {
    (void)state;
    flame_config cfg;
    memset(&cfg, 0xAB, sizeof cfg);
    flame_config_init(&cfg);
    assert_int_equal(cfg.struct_size, sizeof(flame_config));
    assert_int_equal(cfg.max_particles, 16384);
    assert_int_equal(cfg.seed, 1);
    assert_null(cfg.preset);
    flame_config_init(NULL); /* a no-op */
}

static void test_create_null_cfg(void **state) {
    (void)state;
    flame_t *f = NULL;
    assert_int_equal(flame_create(NULL, &f), FLAME_OK);
    assert_non_null(f);
    /* The defaults: the candle with seed 1, the same as an initialised config. */
    flame_t *g = make_flame(1, NULL);
    flame_t *h = make_flame(1, "candle");
    flame_t *all[3] = {f, g, h};
    for (int i = 0; i < 3; ++i) {
        double rate = 0.0;
        assert_int_equal(flame_get_param(all[i], FLAME_PARAM_EMIT_RATE, &rate), FLAME_OK);
        assert_true(rate == 192.0);
        step_n(all[i], 12, STEP);
    }
    snapshot a = snap(f), b = snap(g), c = snap(h);
    assert_true(a.count > 0);
    assert_snap_equal(&a, &b);
    assert_snap_equal(&a, &c);
    snap_free(&a);
    snap_free(&b);
    snap_free(&c);
    flame_destroy(f);
    flame_destroy(g);
    flame_destroy(h);
}

static void test_create_null_out(void **state) {
    (void)state;
    flame_config cfg;
    flame_config_init(&cfg);
    assert_int_equal(flame_create(&cfg, NULL), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(NULL), "out");
    assert_int_equal(flame_create(NULL, NULL), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(NULL), "out");
}

/* flame_create(cfg) fails with r, sets *out to NULL, and names what. */
static void expect_create_fails(const flame_config *cfg, flame_result r, const char *what) {
    static int dummy;
    flame_t *f = (flame_t *)(void *)&dummy;
    assert_int_equal(flame_create(cfg, &f), r);
    assert_null(f);
    assert_contains(flame_last_error(NULL), what);
}

static void test_create_struct_size(void **state) {
    (void)state;
    flame_config cfg;
    /* 0.1's flame_config is 24 bytes on LP64: anything smaller is no version's. */
    const uint32_t small[] = {0, 1, 4, 16, 23};
    for (size_t i = 0; i < sizeof small / sizeof small[0]; ++i) {
        flame_config_init(&cfg);
        cfg.struct_size = small[i];
        expect_create_fails(&cfg, FLAME_ERR_INVALID_ARGUMENT, "struct_size");
    }
    const uint32_t large[] = {(uint32_t)sizeof cfg + 1, (uint32_t)sizeof cfg + 8, 4096,
                              UINT32_MAX};
    for (size_t i = 0; i < sizeof large / sizeof large[0]; ++i) {
        flame_config_init(&cfg);
        cfg.struct_size = large[i];
        expect_create_fails(&cfg, FLAME_ERR_INVALID_ARGUMENT, "struct_size");
    }
    flame_config_init(&cfg);
    cfg.struct_size = sizeof cfg;
    flame_t *f = NULL;
    assert_int_equal(flame_create(&cfg, &f), FLAME_OK);
    assert_non_null(f);
    flame_destroy(f);
}

/* The sizes of 0.1 (24 bytes on LP64) and 0.2 (32) are accepted, those
   between versions refused (they would cut a pointer in two). A binary built
   against 0.2 binds to flame_config_init@FLAME_0.2, which writes 0.2's 32
   bytes and not one more; the library then reads no field beyond them (the
   memory hooks behind are garbage here, and the flame works). */
static void test_config_0_2(void **state) {
    (void)state;
    const uint32_t size_0_2 = (uint32_t)(offsetof(flame_config, scene_text) + sizeof(const char *));
    const uint32_t between[] = {size_0_2 - 4, size_0_2 + 4, size_0_2 + 8, (uint32_t)sizeof(flame_config) - 8};
    flame_config cfg;
    for (size_t i = 0; i < sizeof between / sizeof between[0]; ++i) {
        flame_config_init(&cfg);
        cfg.struct_size = between[i];
        expect_create_fails(&cfg, FLAME_ERR_INVALID_ARGUMENT, "struct_size");
    }
    void (*init_0_2)(flame_config *) =
        (void (*)(flame_config *))dlvsym(RTLD_DEFAULT, "flame_config_init", "FLAME_0.2");
    assert_non_null(init_0_2);
    unsigned char raw[sizeof(flame_config)];
    memset(raw, 0xab, sizeof raw);
    init_0_2((flame_config *)(void *)raw);
    for (size_t i = size_0_2; i < sizeof raw; ++i) assert_int_equal(raw[i], 0xab);
    memcpy(&cfg, raw, sizeof cfg);
    assert_int_equal(cfg.struct_size, size_0_2);
    assert_int_equal(cfg.max_particles, 16384);
    flame_t *f = NULL;
    assert_int_equal(flame_create(&cfg, &f), FLAME_OK);
    assert_int_equal(flame_step(f, STEP), FLAME_OK);
    assert_int_equal(flame_set_threads(f, 2), FLAME_OK);
    assert_int_equal(flame_step(f, STEP), FLAME_OK);
    flame_destroy(f);
}

static void test_create_max_particles(void **state) {
    (void)state;
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.max_particles = 0;
    expect_create_fails(&cfg, FLAME_ERR_INVALID_ARGUMENT, "max_particles");
    cfg.max_particles = (1u << 24) + 1u;
    expect_create_fails(&cfg, FLAME_ERR_INVALID_ARGUMENT, "max_particles");
    cfg.max_particles = UINT32_MAX;
    expect_create_fails(&cfg, FLAME_ERR_INVALID_ARGUMENT, "max_particles");

    cfg.max_particles = 1;
    flame_t *f = NULL;
    assert_int_equal(flame_create(&cfg, &f), FLAME_OK);
    assert_non_null(f);
    step_n(f, 12, STEP);
    /* Births beyond the capacity are dropped and counted. */
    flame_stats s = get_stats(f);
    assert_true(s.particles <= 1);
    assert_int_equal(flame_particle_count(f), s.particles);
    assert_true(s.dropped > 0);
    assert_true(s.emitted >= s.dropped + s.particles);
    flame_destroy(f);
}

static void test_create_unknown_preset(void **state) {
    (void)state;
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.preset = "no-such-preset";
    expect_create_fails(&cfg, FLAME_ERR_NOT_FOUND, "no-such-preset");
    const char *msg = flame_last_error(NULL);
    for (int32_t i = 0; i < flame_preset_count(); ++i) assert_contains(msg, flame_preset_name(i));
    assert_contains(msg, "candle");
    assert_contains(msg, "bonfire");
    cfg.preset = "";
    expect_create_fails(&cfg, FLAME_ERR_NOT_FOUND, "candle");
    cfg.preset = "Candle"; /* names are exact */
    expect_create_fails(&cfg, FLAME_ERR_NOT_FOUND, "bonfire");
}

static void test_create_preset_copied(void **state) {
    (void)state;
    /* cfg->preset is read only during flame_create: the string may go at once. */
    char *name = malloc(16);
    assert_non_null(name);
    strcpy(name, "bonfire");
    flame_t *f = make_flame(4, name);
    memset(name, 'x', 15);
    name[15] = '\0';
    free(name);
    flame_t *g = make_flame(4, "bonfire");
    assert_same_after(f, g, 12);
    flame_destroy(f);
    flame_destroy(g);
}

static void test_presets(void **state) {
    (void)state;
    const int32_t n = flame_preset_count();
    assert_true(n >= 2);
    int candle = 0, bonfire = 0;
    for (int32_t i = 0; i < n; ++i) {
        const char *name = flame_preset_name(i);
        assert_non_null(name);
        assert_true(name[0] != '\0');
        assert_ptr_equal(name, flame_preset_name(i)); /* static */
        candle += strcmp(name, "candle") == 0;
        bonfire += strcmp(name, "bonfire") == 0;
        for (int32_t j = 0; j < i; ++j) assert_string_not_equal(name, flame_preset_name(j));
        /* Every listed preset can be created and stepped. */
        flame_t *f = make_flame(7, name);
        step_n(f, 12, STEP);
        assert_true(flame_particle_count(f) > 0);
        flame_destroy(f);
    }
    assert_int_equal(candle, 1);
    assert_int_equal(bonfire, 1);
    assert_null(flame_preset_name(-1));
    assert_null(flame_preset_name(n));
    assert_null(flame_preset_name(INT32_MIN));
    assert_null(flame_preset_name(INT32_MAX));
}

static void test_destroy_null(void **state) {
    (void)state;
    flame_destroy(NULL);
}

/* ---- stepping ----------------------------------------------------------- */

static void test_step_refusals(void **state) {
    (void)state;
    assert_int_equal(flame_step(NULL, STEP), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(NULL), "f ");

    flame_t *f = make_flame(3, NULL);
    flame_t *twin = make_flame(3, NULL); /* the same flame, never given a bad call */
    step_n(f, 12, STEP);
    step_n(twin, 12, STEP);
    snapshot before = snap(f);
    assert_true(before.count > 0);
    const double bad[] = {NAN, -NAN, INFINITY, -INFINITY, -STEP, -1.0, -1e-300, -DBL_MAX};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        assert_int_equal(flame_step(f, bad[i]), FLAME_ERR_INVALID_ARGUMENT);
        assert_contains(flame_last_error(f), "dt");
        assert_unchanged(f, &before);
    }
    /* dt = 0 (and -0) does nothing. */
    assert_int_equal(flame_step(f, 0.0), FLAME_OK);
    assert_unchanged(f, &before);
    assert_int_equal(flame_step(f, -0.0), FLAME_OK);
    assert_unchanged(f, &before);

    /* More than 2^20 substeps in one call is refused and changes nothing. */
    const double huge[] = {1e6, 1e300, DBL_MAX};
    for (size_t i = 0; i < sizeof huge / sizeof huge[0]; ++i) {
        assert_int_equal(flame_step(f, huge[i]), FLAME_ERR_INVALID_ARGUMENT);
        assert_contains(flame_last_error(f), "dt");
        assert_unchanged(f, &before);
    }

    /* The refused calls left no hidden trace: the flame goes on as its twin. */
    assert_same_after(f, twin, 12);
    snap_free(&before);
    flame_destroy(f);
    flame_destroy(twin);
}

static void test_reset(void **state) {
    (void)state;
    assert_int_equal(flame_reset(NULL), FLAME_ERR_INVALID_ARGUMENT);

    flame_t *f = make_flame(11, NULL);
    step_n(f, 30, STEP);
    assert_true(flame_particle_count(f) > 0);
    assert_int_equal(flame_reset(f), FLAME_OK);
    flame_stats s = get_stats(f);
    assert_true(s.time == 0.0);
    assert_int_equal(s.particles, 0);
    assert_int_equal(s.steps, 0);
    assert_int_equal(s.emitted, 0);
    assert_int_equal(s.dropped, 0);
    assert_int_equal(flame_particle_count(f), 0);

    /* After a reset the flame replays a fresh one with the same seed. */
    flame_t *fresh = make_flame(11, NULL);
    snapshot a = snap(f), b = snap(fresh);
    assert_snap_equal(&a, &b);
    snap_free(&a);
    snap_free(&b);
    for (int i = 0; i < 48; ++i) {
        assert_int_equal(flame_step(f, STEP), FLAME_OK);
        assert_int_equal(flame_step(fresh, STEP), FLAME_OK);
        if (i % 8 == 7 || i == 47) {
            a = snap(f);
            b = snap(fresh);
            assert_true(a.count > 0);
            assert_snap_equal(&a, &b);
            snap_free(&a);
            snap_free(&b);
        }
    }
    /* And again: resets do not accumulate anything. */
    assert_int_equal(flame_reset(f), FLAME_OK);
    assert_int_equal(flame_reset(f), FLAME_OK);
    assert_int_equal(flame_reset(fresh), FLAME_OK);
    assert_same_after(f, fresh, 20);
    flame_destroy(f);
    flame_destroy(fresh);
}

static void test_reset_keeps_parameters(void **state) {
    (void)state;
    /* A reset keeps the current parameters: it replays a fresh flame given the
       same changes before its first step. */
    flame_t *f = make_flame(21, NULL), *fresh = make_flame(21, NULL);
    step_n(f, 10, STEP);
    flame_t *both[2] = {f, fresh};
    for (int i = 0; i < 2; ++i) {
        assert_int_equal(flame_set_param(both[i], FLAME_PARAM_EMIT_RATE, 300.0), FLAME_OK);
        assert_int_equal(flame_set_param(both[i], FLAME_PARAM_BUOYANCY_K, 3.0), FLAME_OK);
        assert_int_equal(flame_set_param(both[i], FLAME_PARAM_VORTEX_COUNT, 10.0), FLAME_OK);
        assert_int_equal(flame_set_param(both[i], FLAME_PARAM_PARTICLE_LIFETIME, 0.3), FLAME_OK);
    }
    assert_int_equal(flame_reset(f), FLAME_OK);
    double v = 0.0;
    assert_int_equal(flame_get_param(f, FLAME_PARAM_EMIT_RATE, &v), FLAME_OK);
    assert_true(v == 300.0);
    assert_same_after(f, fresh, 24);
    flame_destroy(f);
    flame_destroy(fresh);
}

/* The state hash: equal for equal flames, different after a step or for
 * another seed, unchanged by a refused call. */
static void test_state_hash(void **state) {
    (void)state;
    flame_t *a = make_flame(5, NULL), *b = make_flame(5, NULL), *c = make_flame(6, NULL);
    uint64_t ha, hb, hc, h0;
    assert_int_equal(flame_state_hash(a, &h0), FLAME_OK);
    step_n(a, 24, STEP);
    step_n(b, 24, STEP);
    step_n(c, 24, STEP);
    assert_int_equal(flame_state_hash(a, &ha), FLAME_OK);
    assert_int_equal(flame_state_hash(b, &hb), FLAME_OK);
    assert_int_equal(flame_state_hash(c, &hc), FLAME_OK);
    assert_true(ha == hb);
    assert_true(ha != hc);
    assert_true(ha != h0);
    assert_int_equal(flame_set_param(a, FLAME_PARAM_BUOYANCY_K, NAN), FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(flame_step(a, -1.0), FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(flame_state_hash(a, &ha), FLAME_OK);
    assert_true(ha == hb);
    /* A parameter change is part of the state. */
    assert_int_equal(flame_set_param(b, FLAME_PARAM_BUOYANCY_K, 2.0), FLAME_OK);
    assert_int_equal(flame_state_hash(b, &hb), FLAME_OK);
    assert_true(ha != hb);
    assert_int_equal(flame_state_hash(NULL, &ha), FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(flame_state_hash(a, NULL), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(a), "hash");
    flame_destroy(a);
    flame_destroy(b);
    flame_destroy(c);
}

static void test_determinism(void **state) {
    (void)state;
    flame_t *a = make_flame(42, NULL), *b = make_flame(42, NULL), *c = make_flame(43, NULL);
    step_n(a, 48, STEP);
    step_n(b, 48, STEP);
    step_n(c, 48, STEP);
    snapshot sa = snap(a), sb = snap(b), sc = snap(c);
    assert_true(sa.count > 0);
    assert_snap_equal(&sa, &sb);
    /* Another seed: another flame. */
    assert_true(sc.count > 0);
    assert_true(sa.count != sc.count ||
                memcmp(sa.positions, sc.positions, sizeof(float) * 3 * sa.count) != 0);
    snap_free(&sa);
    snap_free(&sb);
    snap_free(&sc);
    flame_destroy(a);
    flame_destroy(b);
    flame_destroy(c);

    /* The bonfire too, with a seed above 32 bits. */
    const uint64_t seed = 0x123456789abcdefULL;
    a = make_flame(seed, "bonfire");
    b = make_flame(seed, "bonfire");
    c = make_flame(seed ^ (1ULL << 40), "bonfire");
    step_n(a, 24, STEP);
    step_n(b, 24, STEP);
    step_n(c, 24, STEP);
    sa = snap(a);
    sb = snap(b);
    sc = snap(c);
    assert_true(sa.count > 0);
    assert_snap_equal(&sa, &sb);
    assert_true(sa.count != sc.count ||
                memcmp(sa.positions, sc.positions, sizeof(float) * 3 * sa.count) != 0);
    snap_free(&sa);
    snap_free(&sb);
    snap_free(&sc);
    flame_destroy(a);
    flame_destroy(b);
    flame_destroy(c);
}

/* ---- state -------------------------------------------------------------- */

static void test_get_particles(void **state) {
    (void)state;
    uint32_t n = 99;
    assert_int_equal(flame_get_particles(NULL, NULL, NULL, 0, &n), FLAME_ERR_INVALID_ARGUMENT);

    flame_t *f = make_flame(5, NULL);
    /* A fresh flame has no particles. */
    assert_int_equal(flame_get_particles(f, NULL, NULL, 0, &n), FLAME_OK);
    assert_int_equal(n, 0);
    step_n(f, 12, STEP);
    const uint32_t live = flame_particle_count(f);
    assert_true(live > 1);

    float pos[3] = {0}, temp[1] = {0};
    assert_int_equal(flame_get_particles(f, pos, temp, 1, NULL), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(f), "count");
    assert_int_equal(flame_get_particles(f, NULL, NULL, 0, NULL), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(f), "count");

    /* Count only. */
    n = 0;
    assert_int_equal(flame_get_particles(f, NULL, NULL, 0, &n), FLAME_OK);
    assert_int_equal(n, live);

    /* Too small a capacity: refused, with the count needed, arrays untouched. */
    float *p = malloc(sizeof(float) * 3 * live), *t = malloc(sizeof(float) * live);
    assert_non_null(p);
    assert_non_null(t);
    memset(p, 0xAB, sizeof(float) * 3 * live);
    memset(t, 0xAB, sizeof(float) * live);
    n = 0;
    assert_int_equal(flame_get_particles(f, p, t, live - 1, &n), FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(n, live);
    assert_contains(flame_last_error(f), "capacity");
    n = 0;
    assert_int_equal(flame_get_particles(f, p, NULL, 0, &n), FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(n, live);
    n = 0;
    assert_int_equal(flame_get_particles(f, NULL, t, live - 1, &n), FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(n, live);

    /* One array or both. */
    n = 0;
    assert_int_equal(flame_get_particles(f, p, NULL, live, &n), FLAME_OK);
    assert_int_equal(n, live);
    n = 0;
    assert_int_equal(flame_get_particles(f, NULL, t, live, &n), FLAME_OK);
    assert_int_equal(n, live);
    float *p2 = malloc(sizeof(float) * 3 * live), *t2 = malloc(sizeof(float) * live);
    assert_non_null(p2);
    assert_non_null(t2);
    assert_int_equal(flame_get_particles(f, p2, t2, live + 100, &n), FLAME_OK);
    assert_int_equal(n, live);
    assert_memory_equal(p, p2, sizeof(float) * 3 * live);
    assert_memory_equal(t, t2, sizeof(float) * live);
    for (uint32_t i = 0; i < live; ++i) {
        assert_true(isfinite(p[3 * i]) && isfinite(p[3 * i + 1]) && isfinite(p[3 * i + 2]));
        assert_true(isfinite(t[i]) && t[i] >= 0.0f);
    }
    free(p);
    free(t);
    free(p2);
    free(t2);
    flame_destroy(f);
}

static void test_get_stats(void **state) {
    (void)state;
    flame_stats s;
    memset(&s, 0, sizeof s);
    s.struct_size = sizeof s;
    assert_int_equal(flame_get_stats(NULL, &s), FLAME_ERR_INVALID_ARGUMENT);

    flame_t *f = make_flame(9, NULL);
    assert_int_equal(flame_get_stats(f, NULL), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(f), "stats");

    /* 0.1's flame_stats is 48 bytes, the smallest accepted; larger than this
       library's is refused. */
    assert_int_equal(offsetof(flame_stats, effects), 48);
    struct {
        flame_stats s;
        unsigned char extra[64];
    } big;
    const uint32_t sizes[] = {0, 4, 40, 47, (uint32_t)sizeof(flame_stats) + 1,
                              (uint32_t)sizeof(flame_stats) + 8, (uint32_t)sizeof big, UINT32_MAX};
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; ++i) {
        memset(&big, 0xAB, sizeof big);
        big.s.struct_size = sizes[i];
        assert_int_equal(flame_get_stats(f, &big.s), FLAME_ERR_INVALID_ARGUMENT);
        assert_contains(flame_last_error(f), "struct_size");
    }

    /* A fresh flame. */
    s = get_stats(f);
    assert_int_equal(s.struct_size, sizeof s);
    assert_int_equal(s.particles, 0);
    assert_int_equal(s.reserved0, 0);
    assert_int_equal(s.steps, 0);
    assert_int_equal(s.emitted, 0);
    assert_int_equal(s.dropped, 0);
    assert_true(s.time == 0.0);
    double vortex_count = 0.0;
    assert_int_equal(flame_get_param(f, FLAME_PARAM_VORTEX_COUNT, &vortex_count), FLAME_OK);
    assert_true((double)s.vortices >= vortex_count);

    /* Consistent as the flame runs, with dt of several sizes. */
    const double dts[] = {STEP, 0.01, 0.0, 1.0 / 60.0, 0.125, 1e-4, STEP};
    double t = 0.0;
    uint64_t steps = 0;
    for (int round = 0; round < 5; ++round) {
        for (size_t i = 0; i < sizeof dts / sizeof dts[0]; ++i) {
            assert_int_equal(flame_step(f, dts[i]), FLAME_OK);
            t += dts[i];
            s = get_stats(f);
            assert_int_equal(s.struct_size, sizeof s);
            assert_int_equal(s.particles, flame_particle_count(f));
            assert_true((double)s.vortices >= vortex_count);
            assert_int_equal(s.reserved0, 0);
            assert_true(s.emitted >= s.particles);
            assert_true(s.emitted >= s.dropped + s.particles);
            assert_true(s.steps >= steps);
            if (dts[i] > 0.0) assert_true(s.steps > steps);
            steps = s.steps;
            assert_true(s.time == t);
        }
    }
    assert_true(s.particles > 0);
    assert_true(s.emitted > s.particles); /* some have died by now */
    flame_destroy(f);
}

static void test_particle_count(void **state) {
    (void)state;
    assert_int_equal(flame_particle_count(NULL), 0);
    flame_t *f = make_flame(1, NULL);
    assert_int_equal(flame_particle_count(f), 0);
    step_n(f, 6, STEP);
    uint32_t n = 0;
    assert_int_equal(flame_get_particles(f, NULL, NULL, 0, &n), FLAME_OK);
    assert_true(n > 0);
    assert_int_equal(flame_particle_count(f), n);
    flame_destroy(f);
}

static void test_last_error(void **state) {
    (void)state;
    flame_t *f = make_flame(1, NULL);
    assert_non_null(flame_last_error(f));
    assert_string_equal(flame_last_error(f), "");
    /* Successful calls set nothing. */
    step_n(f, 3, STEP);
    assert_string_equal(flame_last_error(f), "");

    assert_int_equal(flame_step(f, NAN), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(f), "dt");
    assert_int_equal(flame_set_param(f, FLAME_PARAM_BUOYANCY_K, INFINITY),
                     FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(f), "buoyancy.k");
    assert_int_equal(flame_get_param(f, FLAME_PARAM_BUOYANCY_K, NULL), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(f), "value");
    assert_int_equal(flame_default_camera(f, 0.0f, NULL), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(f), "cam");

    /* A failure on one flame is not another's message. */
    flame_t *g = make_flame(1, NULL);
    assert_string_equal(flame_last_error(g), "");
    flame_destroy(g);
    flame_destroy(f);
}

/* ---- camera ------------------------------------------------------------- */

/* gluLookAt and gluPerspective, column-major, computed here in double. */
static void reference_camera(const double eye[3], const double target[3], const double up[3],
                             double fov, double aspect, double zn, double zf, double view[16],
                             double proj[16]) {
    double fw[3] = {target[0] - eye[0], target[1] - eye[1], target[2] - eye[2]};
    double l = sqrt(fw[0] * fw[0] + fw[1] * fw[1] + fw[2] * fw[2]);
    for (int i = 0; i < 3; ++i) fw[i] /= l;
    double s[3] = {fw[1] * up[2] - fw[2] * up[1], fw[2] * up[0] - fw[0] * up[2],
                   fw[0] * up[1] - fw[1] * up[0]};
    l = sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
    for (int i = 0; i < 3; ++i) s[i] /= l;
    const double u[3] = {s[1] * fw[2] - s[2] * fw[1], s[2] * fw[0] - s[0] * fw[2],
                         s[0] * fw[1] - s[1] * fw[0]};
    for (int i = 0; i < 16; ++i) view[i] = proj[i] = 0.0;
    for (int c = 0; c < 3; ++c) {
        view[c * 4 + 0] = s[c];
        view[c * 4 + 1] = u[c];
        view[c * 4 + 2] = -fw[c];
    }
    view[12] = -(s[0] * eye[0] + s[1] * eye[1] + s[2] * eye[2]);
    view[13] = -(u[0] * eye[0] + u[1] * eye[1] + u[2] * eye[2]);
    view[14] = fw[0] * eye[0] + fw[1] * eye[1] + fw[2] * eye[2];
    view[15] = 1.0;
    const double f = 1.0 / tan(fov * 3.14159265358979323846 / 360.0);
    proj[0] = f / aspect;
    proj[5] = f;
    proj[10] = (zf + zn) / (zn - zf);
    proj[11] = -1.0;
    proj[14] = 2.0 * zf * zn / (zn - zf);
}

static void assert_camera_near(const flame_camera *cam, const double view[16],
                               const double proj[16]) {
    for (int i = 0; i < 16; ++i) {
        const double tv = 1e-6 * (1.0 + fabs(view[i])), tp = 1e-6 * (1.0 + fabs(proj[i]));
        if (fabs((double)cam->view[i] - view[i]) > tv ||
            fabs((double)cam->proj[i] - proj[i]) > tp) {
            print_error("entry %d: view %.9g (want %.9g), proj %.9g (want %.9g)\n", i,
                        (double)cam->view[i], view[i], (double)cam->proj[i], proj[i]);
            fail();
        }
    }
}

typedef struct look_args {
    const float *eye, *target, *up;
    float fov, aspect, zn, zf;
} look_args;

/* flame_camera_look_at(a) is refused, cam untouched, the message naming what. */
static void expect_look_at_fails(look_args a, const char *what) {
    flame_camera cam, pattern;
    memset(&pattern, 0x5A, sizeof pattern);
    cam = pattern;
    assert_int_equal(flame_camera_look_at(&cam, a.eye, a.target, a.up, a.fov, a.aspect, a.zn, a.zf),
                     FLAME_ERR_INVALID_ARGUMENT);
    assert_memory_equal(&cam, &pattern, sizeof cam);
    if (what) assert_contains(flame_last_error(NULL), what);
}

static void test_camera_look_at_refusals(void **state) {
    (void)state;
    const float eye[3] = {0.0f, 0.0f, 5.0f}, target[3] = {0.0f, 0.0f, 0.0f},
                up[3] = {0.0f, 1.0f, 0.0f};
    const look_args ok = {eye, target, up, 45.0f, 1.0f, 0.1f, 100.0f};
    look_args a;

    /* NULL pointers (cam NULL has nothing to leave untouched). */
    assert_int_equal(flame_camera_look_at(NULL, eye, target, up, 45.0f, 1.0f, 0.1f, 100.0f),
                     FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(NULL), "cam");
    a = ok; a.eye = NULL; expect_look_at_fails(a, "eye");
    a = ok; a.target = NULL; expect_look_at_fails(a, "target");
    a = ok; a.up = NULL; expect_look_at_fails(a, "up");

    /* fov in (0, 180). */
    const float bad_fov[] = {0.0f, -0.0f, -10.0f, 180.0f, 181.0f, 360.0f, NAN, INFINITY, -INFINITY};
    for (size_t i = 0; i < sizeof bad_fov / sizeof bad_fov[0]; ++i) {
        a = ok; a.fov = bad_fov[i]; expect_look_at_fails(a, "fov");
    }
    /* aspect > 0, finite. */
    const float bad_aspect[] = {0.0f, -0.0f, -1.0f, NAN, INFINITY, -INFINITY};
    for (size_t i = 0; i < sizeof bad_aspect / sizeof bad_aspect[0]; ++i) {
        a = ok; a.aspect = bad_aspect[i]; expect_look_at_fails(a, "aspect");
    }
    /* 0 < near < far, finite. */
    const float bad_near[] = {0.0f, -0.0f, -0.1f, NAN, INFINITY, 100.0f, 200.0f};
    for (size_t i = 0; i < sizeof bad_near / sizeof bad_near[0]; ++i) {
        a = ok; a.zn = bad_near[i]; expect_look_at_fails(a, "near");
    }
    const float bad_far[] = {0.1f, 0.05f, 0.0f, -1.0f, NAN, INFINITY};
    for (size_t i = 0; i < sizeof bad_far / sizeof bad_far[0]; ++i) {
        a = ok; a.zf = bad_far[i]; expect_look_at_fails(a, "far");
    }
    /* NaN or infinite in a vector. */
    for (int which = 0; which < 3; ++which) {
        for (int k = 0; k < 3; ++k) {
            for (int v = 0; v < 2; ++v) {
                float e[3], t[3], u[3];
                memcpy(e, eye, sizeof e);
                memcpy(t, target, sizeof t);
                memcpy(u, up, sizeof u);
                float *p = which == 0 ? e : which == 1 ? t : u;
                p[k] = v == 0 ? NAN : INFINITY;
                a = ok; a.eye = e; a.target = t; a.up = u;
                expect_look_at_fails(a, "finite");
            }
        }
    }
    /* eye == target. */
    a = ok; a.target = eye; expect_look_at_fails(a, "eye");
    /* up parallel to the view direction, either way, or zero. */
    const float up_z[3] = {0.0f, 0.0f, 1.0f}, up_mz[3] = {0.0f, 0.0f, -3.0f},
                up_0[3] = {0.0f, 0.0f, 0.0f};
    a = ok; a.up = up_z; expect_look_at_fails(a, "up");
    a = ok; a.up = up_mz; expect_look_at_fails(a, "up");
    a = ok; a.up = up_0; expect_look_at_fails(a, "up");
}

static void test_camera_look_at_matrices(void **state) {
    (void)state;
    flame_camera cam;
    const float eye[3] = {0.0f, 0.0f, 5.0f}, target[3] = {0.0f, 0.0f, 0.0f},
                up[3] = {0.0f, 1.0f, 0.0f};
    memset(&cam, 0x5A, sizeof cam);
    assert_int_equal(flame_camera_look_at(&cam, eye, target, up, 60.0f, 2.0f, 0.5f, 50.0f),
                     FLAME_OK);
    /* Looking down -z from (0, 0, 5): the view is a translation by -5 in z. */
    const float ident[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -5, 1};
    for (int i = 0; i < 16; ++i) assert_float_equal(cam.view[i], ident[i], 1e-6f);
    assert_true(cam.view[14] == -5.0f);
    const double f = 1.0 / tan(30.0 * 3.14159265358979323846 / 180.0);
    assert_float_equal(cam.proj[5], (float)f, 1e-6f);
    assert_float_equal(cam.proj[0], (float)(f / 2.0), 1e-6f);
    assert_float_equal(cam.proj[10], (float)(50.5 / -49.5), 1e-6f);
    assert_float_equal(cam.proj[14], (float)(2.0 * 50.0 * 0.5 / -49.5), 1e-6f);
    assert_true(cam.proj[11] == -1.0f);
    assert_true(cam.proj[15] == 0.0f);
    const int zero[] = {1, 2, 3, 4, 6, 7, 8, 9, 12, 13};
    for (size_t i = 0; i < sizeof zero / sizeof zero[0]; ++i)
        assert_true(cam.proj[zero[i]] == 0.0f);

    /* An oblique camera against gluLookAt and gluPerspective computed here. */
    const float e2[3] = {1.0f, 2.0f, 3.0f}, t2[3] = {-0.5f, 0.25f, 0.0f},
                u2[3] = {0.1f, 1.0f, 0.2f};
    assert_int_equal(flame_camera_look_at(&cam, e2, t2, u2, 35.0f, 0.75f, 0.1f, 100.0f), FLAME_OK);
    const double de[3] = {1.0, 2.0, 3.0}, dt[3] = {-0.5, 0.25, 0.0},
                 du[3] = {(double)0.1f, 1.0, (double)0.2f};
    double view[16], proj[16];
    reference_camera(de, dt, du, 35.0, 0.75, (double)0.1f, 100.0, view, proj);
    assert_camera_near(&cam, view, proj);
    /* The target is on the view axis in front: eye space (0, 0, -|target - eye|). */
    const double dist = sqrt(1.5 * 1.5 + 1.75 * 1.75 + 3.0 * 3.0);
    double ex = 0, ey = 0, ez = 0;
    for (int c = 0; c < 3; ++c) {
        ex += (double)cam.view[c * 4 + 0] * dt[c];
        ey += (double)cam.view[c * 4 + 1] * dt[c];
        ez += (double)cam.view[c * 4 + 2] * dt[c];
    }
    ex += (double)cam.view[12];
    ey += (double)cam.view[13];
    ez += (double)cam.view[14];
    assert_true(fabs(ex) < 1e-5 && fabs(ey) < 1e-5 && fabs(ez + dist) < 1e-5);

    /* An up vector that is not unit nor orthogonal to the view gives the same
       camera: u3 = 5 u2 + 2 (target - eye). */
    flame_camera cam2;
    const float u3[3] = {-2.5f, 1.5f, -5.0f};
    assert_int_equal(flame_camera_look_at(&cam2, e2, t2, u3, 35.0f, 0.75f, 0.1f, 100.0f), FLAME_OK);
    for (int i = 0; i < 16; ++i) {
        assert_float_equal(cam2.view[i], cam.view[i], 1e-6f);
        assert_float_equal(cam2.proj[i], cam.proj[i], 1e-6f);
    }
}

static void test_default_camera(void **state) {
    (void)state;
    flame_camera cam, pattern;
    memset(&pattern, 0x5A, sizeof pattern);
    cam = pattern;
    assert_int_equal(flame_default_camera(NULL, 1.0f, &cam), FLAME_ERR_INVALID_ARGUMENT);
    assert_memory_equal(&cam, &pattern, sizeof cam);

    flame_t *f = make_flame(1, NULL);
    assert_int_equal(flame_default_camera(f, 1.0f, NULL), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(f), "cam");
    const float bad[] = {0.0f, -0.0f, -1.0f, NAN, INFINITY, -INFINITY};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        cam = pattern;
        assert_int_equal(flame_default_camera(f, bad[i], &cam), FLAME_ERR_INVALID_ARGUMENT);
        assert_contains(flame_last_error(f), "aspect");
        assert_memory_equal(&cam, &pattern, sizeof cam);
    }
    const float aspects[] = {1.0f, 4.0f / 3.0f, 0.5f, 16.0f / 9.0f};
    for (size_t i = 0; i < sizeof aspects / sizeof aspects[0]; ++i) {
        assert_int_equal(flame_default_camera(f, aspects[i], &cam), FLAME_OK);
        for (int k = 0; k < 16; ++k) assert_true(isfinite(cam.view[k]) && isfinite(cam.proj[k]));
        assert_true(cam.proj[11] == -1.0f);
        assert_true(cam.view[15] == 1.0f);
        assert_float_equal(cam.proj[0] * aspects[i], cam.proj[5], 1e-5f);
    }
    /* It frames the flame: after a second most particles are in the view. */
    step_n(f, 24, STEP);
    assert_int_equal(flame_default_camera(f, 1.0f, &cam), FLAME_OK);
    uint32_t n = 0;
    assert_int_equal(flame_build_mesh(f, &cam, NULL, 0, &n), FLAME_OK);
    assert_true(n > 0);
    flame_destroy(f);
}

/* ---- rendering ---------------------------------------------------------- */

#define IMG_W 16
#define IMG_H 16
#define IMG_BYTES (IMG_W * IMG_H * 4 + 256)

/* flame_render_rgba refused, the buffer untouched, the message naming what. */
static void expect_render_fails(flame_t *f, const flame_camera *cam, int32_t w, int32_t h,
                                int32_t stride, const char *what) {
    static uint8_t img[IMG_BYTES];
    uint8_t pattern[IMG_BYTES];
    memset(img, 0xAB, sizeof img);
    memset(pattern, 0xAB, sizeof pattern);
    assert_int_equal(flame_render_rgba(f, cam, img, w, h, stride), FLAME_ERR_INVALID_ARGUMENT);
    assert_memory_equal(img, pattern, sizeof img);
    if (what) assert_contains(flame_last_error(f), what);
}

static void test_render_refusals(void **state) {
    (void)state;
    flame_t *f = make_flame(1, NULL);
    step_n(f, 12, STEP);
    flame_camera cam;
    assert_int_equal(flame_default_camera(f, 1.0f, &cam), FLAME_OK);
    snapshot before = snap(f);

    uint8_t img[IMG_BYTES];
    assert_int_equal(flame_render_rgba(NULL, &cam, img, IMG_W, IMG_H, 4 * IMG_W),
                     FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(flame_render_rgba(f, &cam, NULL, IMG_W, IMG_H, 4 * IMG_W),
                     FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(f), "rgba");
    expect_render_fails(f, NULL, IMG_W, IMG_H, 4 * IMG_W, "cam");

    /* width and height in [1, 65536]. */
    const int32_t bad_sizes[] = {0, -1, -16, INT32_MIN, 65537, INT32_MAX};
    for (size_t i = 0; i < sizeof bad_sizes / sizeof bad_sizes[0]; ++i) {
        const int32_t b = bad_sizes[i];
        const int32_t stride = b > 0 && b < INT32_MAX / 4 ? 4 * b : 4 * IMG_W;
        expect_render_fails(f, &cam, b, IMG_H, stride, "width");
        expect_render_fails(f, &cam, IMG_W, b, 4 * IMG_W, "height");
    }
    expect_render_fails(f, &cam, 0, 0, 0, "width");
    /* width * height <= 2^28. */
    expect_render_fails(f, &cam, 65536, 4097, 4 * 65536, "2^28");
    expect_render_fails(f, &cam, 4097, 65536, 4 * 4097, "2^28");
    expect_render_fails(f, &cam, 65536, 65536, 4 * 65536, "2^28");
    expect_render_fails(f, &cam, 16385, 16384, 4 * 16385, "2^28");
    /* stride >= 4 * width. */
    expect_render_fails(f, &cam, IMG_W, IMG_H, 4 * IMG_W - 1, "stride");
    expect_render_fails(f, &cam, IMG_W, IMG_H, 0, "stride");
    expect_render_fails(f, &cam, IMG_W, IMG_H, -4 * IMG_W, "stride");
    expect_render_fails(f, &cam, IMG_W, IMG_H, INT32_MIN, "stride");
    expect_render_fails(f, &cam, 65536, 1, 4 * 65536 - 1, "stride");
    /* A camera with a non-finite entry. */
    for (int i = 0; i < 32; i += 5) {
        for (int v = 0; v < 2; ++v) {
            flame_camera c = cam;
            float *m = i < 16 ? &c.view[i] : &c.proj[i - 16];
            *m = v == 0 ? NAN : -INFINITY;
            expect_render_fails(f, &c, IMG_W, IMG_H, 4 * IMG_W, i < 16 ? "view" : "proj");
        }
    }
    assert_unchanged(f, &before);

    /* The valid call overwrites the whole image and leaves the state alone. */
    memset(img, 0xAB, sizeof img);
    assert_int_equal(flame_render_rgba(f, &cam, img, IMG_W, IMG_H, 4 * IMG_W), FLAME_OK);
    int lit = 0;
    for (int i = 0; i < IMG_W * IMG_H; ++i) {
        const uint8_t *px = img + 4 * i;
        uint8_t m = px[0] > px[1] ? px[0] : px[1];
        m = m > px[2] ? m : px[2];
        assert_int_equal(px[3], m);
        lit += m > 0;
    }
    assert_true(lit > 0);
    /* Bytes past the image are not the image's. */
    for (size_t i = IMG_W * IMG_H * 4; i < sizeof img; ++i) assert_int_equal(img[i], 0xAB);
    /* A render is not a step: the same flame, only its cost counters moved. */
    snapshot after = snap(f);
    assert_true(after.stats.triangles_drawn > before.stats.triangles_drawn);
    assert_true(after.stats.pixels_shaded > before.stats.pixels_shaded);
    after.stats.triangles_drawn = before.stats.triangles_drawn;
    after.stats.pixels_shaded = before.stats.pixels_shaded;
    assert_snap_equal(&after, &before);
    snap_free(&after);
    snap_free(&before);
    flame_destroy(f);
}

static void test_build_mesh(void **state) {
    (void)state;
    flame_t *f = make_flame(1, NULL);
    step_n(f, 12, STEP);
    flame_camera cam;
    assert_int_equal(flame_default_camera(f, 1.0f, &cam), FLAME_OK);
    uint32_t n = 0;
    assert_int_equal(flame_build_mesh(NULL, &cam, NULL, 0, &n), FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(flame_build_mesh(f, NULL, NULL, 0, &n), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(f), "cam");
    assert_int_equal(flame_build_mesh(f, &cam, NULL, 0, NULL), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(f), "count");
    flame_camera nan_cam = cam;
    nan_cam.proj[0] = NAN;
    assert_int_equal(flame_build_mesh(f, &nan_cam, NULL, 0, &n), FLAME_ERR_INVALID_ARGUMENT);

    /* Count only. */
    n = 0;
    assert_int_equal(flame_build_mesh(f, &cam, NULL, 0, &n), FLAME_OK);
    assert_true(n > 0);
    double k = 0.0;
    assert_int_equal(flame_get_param(f, FLAME_PARAM_RENDER_TRIANGLES, &k), FLAME_OK);
    assert_int_equal(n % (3 * (uint32_t)k), 0);
    assert_true(n / (3 * (uint32_t)k) <= flame_particle_count(f));
    const uint32_t need = n;
    n = 0;
    assert_int_equal(flame_build_mesh(f, &cam, NULL, 12345, &n), FLAME_OK);
    assert_int_equal(n, need);

    /* Too small: refused with the size needed, the vertices untouched. */
    flame_vertex *v = malloc(sizeof(flame_vertex) * (need + 1u));
    unsigned char *pattern = malloc(sizeof(flame_vertex) * (need + 1u));
    assert_non_null(v);
    assert_non_null(pattern);
    memset(v, 0xAB, sizeof(flame_vertex) * (need + 1u));
    memset(pattern, 0xAB, sizeof(flame_vertex) * (need + 1u));
    n = 0;
    assert_int_equal(flame_build_mesh(f, &cam, v, need - 1, &n), FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(n, need);
    assert_contains(flame_last_error(f), "capacity");
    n = 0;
    assert_int_equal(flame_build_mesh(f, &cam, v, 0, &n), FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(n, need);
    assert_memory_equal(v, pattern, sizeof(flame_vertex) * (need + 1u));

    /* Exactly enough. */
    n = 0;
    assert_int_equal(flame_build_mesh(f, &cam, v, need, &n), FLAME_OK);
    assert_int_equal(n, need);
    assert_memory_equal(v + need, pattern, sizeof(flame_vertex));
    for (uint32_t i = 0; i < need; ++i) {
        for (int c = 0; c < 3; ++c) {
            assert_true(isfinite(v[i].position[c]));
            assert_true(isfinite(v[i].color[c]) && v[i].color[c] >= 0.0f);
        }
        /* The rim vertices are black. */
        if (i % 3 != 0)
            assert_true(v[i].color[0] == 0.0f && v[i].color[1] == 0.0f && v[i].color[2] == 0.0f);
    }
    free(v);
    free(pattern);
    flame_destroy(f);
}

/* ---- threads ------------------------------------------------------------ */

/* pthreads are in glibc itself from 2.34 on: no -pthread needed to link. */
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 34))
#define FLAME_TEST_THREADS 1
#include <pthread.h>

typedef struct thread_job {
    uint64_t seed;
    snapshot result;
    int fresh_error_empty;
    int own_error_seen;
} thread_job;

static void *thread_main(void *arg) {
    thread_job *job = arg;
    /* This thread has its own message of calls without a flame. */
    job->fresh_error_empty = flame_last_error(NULL)[0] == '\0';
    int32_t id = 0;
    job->own_error_seen = flame_param_find("thread.only", &id) == FLAME_ERR_NOT_FOUND &&
                          strstr(flame_last_error(NULL), "thread.only") != NULL;
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.seed = job->seed;
    flame_t *f = NULL;
    if (flame_create(&cfg, &f) != FLAME_OK) return NULL;
    for (int i = 0; i < 36; ++i) flame_step(f, STEP);
    job->result.stats.struct_size = sizeof job->result.stats;
    flame_get_stats(f, &job->result.stats);
    uint32_t n = flame_particle_count(f);
    job->result.count = n;
    job->result.positions = malloc(sizeof(float) * 3 * (n + 1u));
    job->result.temperatures = malloc(sizeof(float) * (n + 1u));
    if (job->result.positions && job->result.temperatures)
        flame_get_particles(f, job->result.positions, job->result.temperatures, n, &n);
    flame_destroy(f);
    return NULL;
}

static void test_threads(void **state) {
    (void)state;
    /* This thread's message of a failed flame_create. */
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.struct_size = 3;
    flame_t *f = NULL;
    assert_int_equal(flame_create(&cfg, &f), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(NULL), "struct_size");

    /* Different handles in different threads at once: each the same as alone. */
    thread_job jobs[4];
    pthread_t th[4];
    memset(jobs, 0, sizeof jobs);
    for (int i = 0; i < 4; ++i) {
        jobs[i].seed = (uint64_t)(100 + i % 2);
        assert_int_equal(pthread_create(&th[i], NULL, thread_main, &jobs[i]), 0);
    }
    for (int i = 0; i < 4; ++i) assert_int_equal(pthread_join(th[i], NULL), 0);
    /* The other threads' failures did not touch this thread's message. */
    assert_contains(flame_last_error(NULL), "struct_size");
    for (int i = 0; i < 4; ++i) {
        assert_true(jobs[i].fresh_error_empty);
        assert_true(jobs[i].own_error_seen);
        assert_non_null(jobs[i].result.positions);
        assert_true(jobs[i].result.count > 0);
        flame_t *g = make_flame(jobs[i].seed, NULL);
        step_n(g, 36, STEP);
        snapshot alone = snap(g);
        assert_snap_equal(&jobs[i].result, &alone);
        snap_free(&alone);
        snap_free(&jobs[i].result);
        flame_destroy(g);
    }
}
#endif

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_version),
        cmocka_unit_test(test_result_strings),
        cmocka_unit_test(test_config_init),
        cmocka_unit_test(test_create_null_cfg),
        cmocka_unit_test(test_create_null_out),
        cmocka_unit_test(test_create_struct_size),
        cmocka_unit_test(test_config_0_2),
        cmocka_unit_test(test_create_max_particles),
        cmocka_unit_test(test_create_unknown_preset),
        cmocka_unit_test(test_create_preset_copied),
        cmocka_unit_test(test_presets),
        cmocka_unit_test(test_destroy_null),
        cmocka_unit_test(test_step_refusals),
        cmocka_unit_test(test_reset),
        cmocka_unit_test(test_reset_keeps_parameters),
        cmocka_unit_test(test_determinism),
        cmocka_unit_test(test_state_hash),
        cmocka_unit_test(test_get_particles),
        cmocka_unit_test(test_get_stats),
        cmocka_unit_test(test_particle_count),
        cmocka_unit_test(test_last_error),
        cmocka_unit_test(test_camera_look_at_refusals),
        cmocka_unit_test(test_camera_look_at_matrices),
        cmocka_unit_test(test_default_camera),
        cmocka_unit_test(test_render_refusals),
        cmocka_unit_test(test_build_mesh),
#ifdef FLAME_TEST_THREADS
        cmocka_unit_test(test_threads),
#endif
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
