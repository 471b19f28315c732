/*
 * A binary built against flame3d 0.1, run against this library.
 *
 * This file does not include flame3d.h: below is a copy of the 0.1 header's
 * declarations it uses, verbatim, with flame_config and flame_stats as 0.1
 * defined them (24 and 48 bytes on LP64). It is what an application compiled
 * in 0.1 days passes to the library today, so when the real structs grow the
 * library sees a smaller struct_size here, and it must read and write only
 * the bytes that size covers. While they are equal (0.1 itself), the same
 * promise is checked with struct_size set by hand to the 0.1 sizes inside
 * larger, sentinel-filled buffers.
 *
 * Also checked: the 0.1 parameter ids and names (never renumbered) and the
 * result codes a 0.1 caller relies on.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

/* ---- the 0.1 header, copied (only what this test calls) --------------------- */

typedef struct flame flame_t;

typedef enum flame_result {
    FLAME_OK = 0,                   /**< success */
    FLAME_ERR_INVALID_ARGUMENT = 1, /**< NULL, out of range, NaN, wrong size */
    FLAME_ERR_OUT_OF_MEMORY = 2,    /**< an allocation at creation failed */
    FLAME_ERR_NOT_FOUND = 3,        /**< unknown preset or parameter name */
    FLAME_ERR_PARSE = 4,            /**< text that could not be parsed */
    FLAME_ERR_INTERNAL = 5,         /**< a bug: please report it */
    FLAME_RESULT_FORCE32 = 0x7fffffff
} flame_result;

typedef struct flame_config {
    uint32_t struct_size;   /**< sizeof(flame_config); set by flame_config_init */
    uint32_t max_particles; /**< particle capacity, reserved at creation;
                                 1 .. 16777216, default 16384. Births beyond it
                                 are dropped and counted (flame_stats.dropped). */
    uint64_t seed;          /**< any value; same seed, same flame. Default 1. */
    const char *preset;     /**< NULL or "candle" (default), "bonfire";
                                 see flame_preset_name(). Read only during
                                 flame_create(); need not outlive it. */
} flame_config;

typedef struct flame_stats {
    uint32_t struct_size; /**< sizeof(flame_stats) as the caller knows it */
    uint32_t particles;   /**< live particles */
    uint32_t vortices;    /**< vortices in the field, random and fixed */
    uint32_t reserved0;   /**< 0 */
    uint64_t steps;       /**< substeps taken since creation or reset */
    uint64_t emitted;     /**< particles born (including dropped ones) */
    uint64_t dropped;     /**< births refused because max_particles were alive */
    double time;          /**< simulated seconds since creation or reset */
} flame_stats;

uint32_t flame_version_number(void);
const char *flame_result_string(flame_result r);
const char *flame_last_error(const flame_t *f);
void flame_config_init(flame_config *cfg);
/* A binary linked against 0.1 holds an unversioned reference to
   flame_config_init, which the dynamic linker binds to the symbol's oldest
   version, FLAME_0.1 (src/flame3d.map). Linked today, this file names that
   version to be such a binary. */
#if defined(__ELF__)
__asm__(".symver flame_config_init,flame_config_init@FLAME_0.1");
/* Today's flame_config_init, to learn the size it gives now. */
void flame_config_init_today(flame_config *cfg);
__asm__(".symver flame_config_init_today,flame_config_init@FLAME_0.2");
#else
#define flame_config_init_today flame_config_init
#endif
flame_result flame_create(const flame_config *cfg, flame_t **out);
void flame_destroy(flame_t *f);
flame_result flame_step(flame_t *f, double dt);
int32_t flame_param_count(void);
flame_result flame_param_find(const char *name, int32_t *param);
flame_result flame_param_info(int32_t param, const char **name, double *min_value,
                              double *max_value, double *default_value);
uint32_t flame_particle_count(const flame_t *f);
flame_result flame_get_stats(const flame_t *f, flame_stats *stats);
flame_result flame_state_hash(const flame_t *f, uint64_t *hash);

/* ---- the 0.1 layout, as a 0.1 binary has it compiled in --------------------- */

#define CONFIG_0_1_SIZE 24u /* LP64: 4 + 4 + 8 + 8 */
#define STATS_0_1_SIZE 48u  /* up to and including time */

#if defined(__LP64__) || defined(_LP64)
typedef char config_0_1_is_24_bytes[sizeof(flame_config) == CONFIG_0_1_SIZE ? 1 : -1];
typedef char stats_0_1_is_48_bytes[sizeof(flame_stats) == STATS_0_1_SIZE ? 1 : -1];
typedef char preset_at_16[offsetof(flame_config, preset) == 16 ? 1 : -1];
typedef char time_at_40[offsetof(flame_stats, time) == 40 ? 1 : -1];
#endif

#define STEP (1.0 / 24.0)
#define SENTINEL 0xA5
#define BIG 1024 /* larger than any flame_config / flame_stats will be */

static void assert_untouched(const unsigned char *buf, size_t from, size_t to, const char *what) {
    for (size_t i = from; i < to; ++i) {
        if (buf[i] != SENTINEL) {
            print_error("%s: byte %zu (past the caller's %zu bytes) was overwritten (0x%02x)\n",
                        what, i, from, buf[i]);
            fail();
        }
    }
}

static uint64_t hash_after(const flame_config *cfg, int steps) {
    flame_t *f = NULL;
    flame_result r = flame_create(cfg, &f);
    if (r != FLAME_OK) print_error("flame_create: %s\n", flame_last_error(NULL));
    assert_int_equal(r, FLAME_OK);
    for (int i = 0; i < steps; ++i) assert_int_equal(flame_step(f, STEP), FLAME_OK);
    uint64_t h = 0;
    assert_int_equal(flame_state_hash(f, &h), FLAME_OK);
    flame_destroy(f);
    return h;
}

/* The size flame_config_init gives today, learnt from a large buffer. */
static uint32_t current_config_size(void) {
    union { flame_config cfg; unsigned char bytes[BIG]; } u;
    memset(u.bytes, SENTINEL, sizeof u.bytes);
    flame_config_init_today(&u.cfg);
    return u.cfg.struct_size;
}

/* A 0.1 binary's first call: flame_config_init on its 24-byte struct. It must
   get the 0.1 defaults and nothing written past its struct (else its stack is
   overwritten). */
static void test_config_init_0_1(void **state) {
    (void)state;
    union { flame_config cfg; unsigned char bytes[BIG]; } u;
    memset(u.bytes, SENTINEL, sizeof u.bytes);
    flame_config_init(&u.cfg);
    const uint32_t size = u.cfg.struct_size;
    if (size > CONFIG_0_1_SIZE)
        print_error("flame_config_init writes struct_size = %u: a 0.1 binary's flame_config is "
                    "%u bytes, so the library must not write more than that into it\n",
                    size, CONFIG_0_1_SIZE);
    assert_untouched(u.bytes, CONFIG_0_1_SIZE, sizeof u.bytes,
                     "flame_config_init into a 0.1 flame_config");
    assert_true(size >= CONFIG_0_1_SIZE);
    assert_int_equal(u.cfg.max_particles, 16384);
    assert_true(u.cfg.seed == 1);
    assert_null(u.cfg.preset);
}

/* A config of exactly the 0.1 size is accepted; the fields it lacks take
   their defaults, so it makes the same flame as today's full config. */
static void test_config_0_1_size_works(void **state) {
    (void)state;
    flame_config old;
    memset(&old, 0, sizeof old);
    old.struct_size = CONFIG_0_1_SIZE;
    old.max_particles = 4096;
    old.seed = 5;
    old.preset = "bonfire";
    const uint64_t h_old = hash_after(&old, 24);

    /* Today's config, filled by flame_config_init in a buffer large enough,
       with the same 0.1 fields (their offsets never change). */
    union { flame_config cfg; unsigned char bytes[BIG]; } u;
    memset(u.bytes, 0, sizeof u.bytes);
    flame_config_init(&u.cfg);
    assert_true(u.cfg.struct_size >= CONFIG_0_1_SIZE);
    u.cfg.max_particles = 4096;
    u.cfg.seed = 5;
    u.cfg.preset = "bonfire";
    assert_true(hash_after(&u.cfg, 24) == h_old);

    /* And a different 0.1 config makes a different flame: the fields are read. */
    old.seed = 6;
    assert_true(hash_after(&old, 24) != h_old);
}

/* Sizes no version knows are refused with a message naming struct_size. */
static void test_config_bad_sizes(void **state) {
    (void)state;
    flame_config old;
    memset(&old, 0, sizeof old);
    old.max_particles = 16384;
    old.seed = 1;
    /* Between two released sizes a field (scene_text, a pointer) would be cut. */
    const uint32_t bad[] = {0, 4, CONFIG_0_1_SIZE - 1, CONFIG_0_1_SIZE + 1, CONFIG_0_1_SIZE + 4,
                            current_config_size() - 1, current_config_size() + 1, 0xffffffffu};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        old.struct_size = bad[i];
        flame_t *f = (flame_t *)&old; /* must be set to NULL on failure */
        assert_int_equal(flame_create(&old, &f), FLAME_ERR_INVALID_ARGUMENT);
        assert_null(f);
        assert_non_null(strstr(flame_last_error(NULL), "struct_size"));
    }
}

/* flame_get_stats with the 0.1 size (48) writes exactly 48 bytes, with the
   right values; and for every size it accepts, exactly that many. */
static void test_stats_0_1(void **state) {
    (void)state;
    flame_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.struct_size = CONFIG_0_1_SIZE;
    cfg.max_particles = 16384;
    cfg.seed = 3;
    flame_t *f = NULL;
    assert_int_equal(flame_create(&cfg, &f), FLAME_OK);
    for (int i = 0; i < 30; ++i) assert_int_equal(flame_step(f, STEP), FLAME_OK);

    union { flame_stats s; unsigned char bytes[BIG]; } u;
    memset(u.bytes, SENTINEL, sizeof u.bytes);
    u.s.struct_size = STATS_0_1_SIZE;
    assert_int_equal(flame_get_stats(f, &u.s), FLAME_OK);
    assert_untouched(u.bytes, STATS_0_1_SIZE, sizeof u.bytes, "flame_get_stats, struct_size 48");
    assert_int_equal(u.s.struct_size, STATS_0_1_SIZE);
    assert_int_equal(u.s.particles, flame_particle_count(f));
    assert_true(u.s.particles > 0);
    assert_true(u.s.vortices > 0);
    assert_int_equal(u.s.reserved0, 0);
    assert_true(u.s.steps >= 30);
    assert_true(u.s.emitted >= u.s.particles);
    assert_true(u.s.dropped == 0);
    assert_true(u.s.time > 30 * STEP - 1e-9 && u.s.time < 30 * STEP + 1e-9);

    /* Every size in [48, today's] in steps of 8 (whole fields): accepted and
       written exactly; the first size past today's is refused, nothing written. */
    uint32_t largest = 0;
    for (uint32_t size = STATS_0_1_SIZE; size <= BIG - 8; size += 8) {
        memset(u.bytes, SENTINEL, sizeof u.bytes);
        u.s.struct_size = size;
        const flame_result r = flame_get_stats(f, &u.s);
        if (r != FLAME_OK) {
            assert_int_equal(r, FLAME_ERR_INVALID_ARGUMENT);
            assert_non_null(strstr(flame_last_error(f), "struct_size"));
            assert_int_equal(u.s.struct_size, size);
            assert_untouched(u.bytes, 4, sizeof u.bytes, "a refused flame_get_stats");
            break;
        }
        largest = size;
        assert_untouched(u.bytes, size, sizeof u.bytes, "flame_get_stats");
        assert_true(u.s.time > 30 * STEP - 1e-9 && u.s.time < 30 * STEP + 1e-9);
    }
    assert_true(largest >= STATS_0_1_SIZE);

    /* Smaller than 0.1's: refused. */
    memset(u.bytes, SENTINEL, sizeof u.bytes);
    u.s.struct_size = STATS_0_1_SIZE - 8;
    assert_int_equal(flame_get_stats(f, &u.s), FLAME_ERR_INVALID_ARGUMENT);
    assert_untouched(u.bytes, 4, sizeof u.bytes, "flame_get_stats, struct_size 40");
    flame_destroy(f);
}

/* The parameters of 0.1, by id: same names, found by name at the same ids. */
static void test_param_ids_0_1(void **state) {
    (void)state;
    static const char *const names_0_1[] = {
        "sim.max_substep",    "particle.lifetime",  "emit.rate",
        "emit.grid",          "emit.size",          "emit.jitter",
        "buoyancy.k",         "temperature.max",    "temperature.curve",
        "interaction.k",      "vortex.count",       "vortex.radius_min",
        "vortex.radius_max",  "vortex.core_ratio",  "vortex.speed_min",
        "vortex.speed_max",   "vortex.lifetime_min", "vortex.lifetime_max",
        "color.r",            "color.g",            "color.b",
        "color.threshold",    "render.radius",      "render.triangles",
        "particle.lifetime_jitter",
    };
    const int32_t n = (int32_t)(sizeof names_0_1 / sizeof names_0_1[0]);
    assert_true(flame_param_count() >= n);
    for (int32_t id = 0; id < n; ++id) {
        const char *name = NULL;
        assert_int_equal(flame_param_info(id, &name, NULL, NULL, NULL), FLAME_OK);
        assert_non_null(name);
        assert_string_equal(name, names_0_1[id]);
        int32_t found = -1;
        assert_int_equal(flame_param_find(names_0_1[id], &found), FLAME_OK);
        assert_int_equal(found, id);
    }
}

/* What a 0.1 caller relies on: the same major version, the result codes. */
static void test_version_and_results(void **state) {
    (void)state;
    const uint32_t v = flame_version_number();
    assert_int_equal(v / 10000, 0);
    assert_true(v >= 100);
    assert_string_equal(flame_result_string(FLAME_OK), "ok");
    assert_string_equal(flame_result_string(FLAME_ERR_INVALID_ARGUMENT), "invalid argument");
    assert_string_equal(flame_result_string(FLAME_ERR_NOT_FOUND), "not found");
    int32_t id = 0;
    assert_int_equal(flame_param_find("no.such.param", &id), FLAME_ERR_NOT_FOUND);
    flame_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.struct_size = CONFIG_0_1_SIZE;
    cfg.max_particles = 0;
    flame_t *f = NULL;
    assert_int_equal(flame_create(&cfg, &f), FLAME_ERR_INVALID_ARGUMENT);
    cfg.max_particles = 16;
    cfg.preset = "no-such-preset";
    assert_int_equal(flame_create(&cfg, &f), FLAME_ERR_NOT_FOUND);
}

/* ctest runs flame_config_init's check on its own (abi_0_1_config_init,
   "--only test_config_init_0_1") and the rest as abi_0_1 ("--skip ..."). */
int main(int argc, char **argv) {
    if (argc == 3 && strcmp(argv[1], "--only") == 0) cmocka_set_test_filter(argv[2]);
    else if (argc == 3 && strcmp(argv[1], "--skip") == 0) cmocka_set_skip_filter(argv[2]);
    else if (argc != 1) {
        fprintf(stderr, "usage: %s [--only PATTERN | --skip PATTERN]\n", argv[0]);
        return 2;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_config_init_0_1),
        cmocka_unit_test(test_config_0_1_size_works),
        cmocka_unit_test(test_config_bad_sizes),
        cmocka_unit_test(test_stats_0_1),
        cmocka_unit_test(test_param_ids_0_1),
        cmocka_unit_test(test_version_and_results),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
