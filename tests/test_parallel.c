/*
 * Work split over threads (flame3d.h, Threads): the built-in pool with 1, 2
 * and 3 threads and two host task systems (one that runs the ranges backwards
 * on the caller with shuffled worker numbers, one that defers them to finish
 * and runs them on two threads of its own) give, bit for bit, the same
 * particles (state hash), the same images (8-bit and float) and the same
 * work counters; so does the pool whose threads never spin (they sleep after
 * every job, and every job meets them waking) or spin through a whole step
 * (flame_set_thread_spin). Scenes large enough that every parallel part is
 * split: the wall (600 particles), a 12,000-particle flame with
 * Barnes-Hut, and a flame of births and deaths alone whose removals move
 * many survivors.
 */
#include <math.h>
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "flame3d.h"

#define W 96
#define H 128
#define STEPS 8

static const char *const big_scene =
    "name = \"big\"\n"
    "effects = [\"random_vortices\", \"fixed_vortices\", \"interaction\", \"buoyancy\", "
    "\"temperature_fade\"]\n"
    "[params]\n"
    "emit.rate = 48000.0\n"
    "particle.lifetime = 0.25\n"
    "interaction.theta = 0.7\n"
    "interaction.k = 0.00005\n"
    "vortex.count = 60\n";

typedef struct result {
    uint64_t state, rgba, rgbf;
    flame_stats stats;
    uint32_t particles;
} result;

static uint64_t fnv1a(uint64_t h, const void *data, size_t n) {
    const uint8_t *p = data;
    for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001b3ull;
    return h;
}

/* ---- host task systems --------------------------------------------------- */

typedef struct host {
    uint32_t workers;
    int enqueued, finished;
    /* the deferred task */
    flame_task_fn *task;
    uint32_t count, min_range;
    void *context;
} host;

/* Ranges of min_range items, last first, on the caller, workers shuffled. */
static void *enqueue_backwards(flame_task_fn *task, uint32_t count, uint32_t min_range,
                               void *context, void *user) {
    host *h = user;
    ++h->enqueued;
    uint32_t ranges = (count + min_range - 1) / min_range;
    for (uint32_t r = ranges; r-- > 0;) {
        const uint32_t b = r * min_range, e = b + min_range < count ? b + min_range : count;
        task(b, e, (r * 7 + 3) % h->workers, context);
    }
    return NULL;
}

static void finish_never(void *task, void *user) {
    (void)task;
    ++((host *)user)->finished; /* enqueue_backwards returns NULL: never called */
}

typedef struct lane {
    host *h;
    uint32_t worker;
} lane;

/* Worker w runs ranges w, w + 2, ...: two threads at once. */
static void *lane_main(void *arg) {
    const lane *l = arg;
    const host *h = l->h;
    for (uint32_t b = l->worker * h->min_range; b < h->count; b += 2 * h->min_range) {
        const uint32_t e = b + h->min_range < h->count ? b + h->min_range : h->count;
        h->task(b, e, l->worker, h->context);
    }
    return NULL;
}

static void *enqueue_deferred(flame_task_fn *task, uint32_t count, uint32_t min_range,
                              void *context, void *user) {
    host *h = user;
    ++h->enqueued;
    h->task = task;
    h->count = count;
    h->min_range = min_range;
    h->context = context;
    return h;
}

static void finish_deferred(void *task, void *user) {
    host *h = user;
    assert_ptr_equal(task, h);
    ++h->finished;
    pthread_t t;
    lane lanes[2] = {{h, 0}, {h, 1}};
    assert_int_equal(pthread_create(&t, NULL, lane_main, &lanes[1]), 0);
    lane_main(&lanes[0]);
    assert_int_equal(pthread_join(t, NULL), 0);
}

/* ---- the runs ---------------------------------------------------------- */

typedef enum mode { POOL, POOL_NO_SPIN, POOL_LONG_SPIN, BACKWARDS, DEFERRED } mode;

static flame_t *make(const char *preset, const char *text, uint32_t capacity) {
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.preset = preset;
    cfg.scene_text = text;
    if (capacity > 0) cfg.max_particles = capacity;
    flame_t *f = NULL;
    if (flame_create(&cfg, &f) != FLAME_OK) print_error("%s\n", flame_last_error(NULL));
    assert_non_null(f);
    return f;
}

static result run(const char *preset, const char *text, uint32_t capacity, mode m, uint32_t threads, host *h) {
    flame_t *f = make(preset, text, capacity);
    if (m == POOL_NO_SPIN) assert_ok(flame_set_thread_spin(f, 0.0));
    if (m == POOL_LONG_SPIN) assert_ok(flame_set_thread_spin(f, 0.05));
    if (m == POOL || m == POOL_NO_SPIN || m == POOL_LONG_SPIN) {
        assert_ok(flame_set_threads(f, threads));
    } else {
        h->workers = threads;
        assert_ok(flame_set_task_callbacks(f, threads,
                                           m == BACKWARDS ? enqueue_backwards : enqueue_deferred,
                                           m == BACKWARDS ? finish_never : finish_deferred, h));
    }
    uint32_t got = 0;
    assert_ok(flame_get_threads(f, &got));
    assert_int_equal(got, threads);
    flame_camera cam;
    assert_ok(flame_default_camera(f, (float)W / H, &cam));
    uint8_t *rgba = malloc(W * H * 4);
    float *rgbf = malloc(W * H * 4 * sizeof(float));
    assert_non_null(rgba);
    assert_non_null(rgbf);
    result r;
    memset(&r, 0, sizeof r);
    r.rgba = r.rgbf = 0xcbf29ce484222325ull;
    for (int s = 0; s < STEPS; ++s) {
        assert_ok(flame_step(f, 1.0 / 24.0));
        assert_ok(flame_render_rgba(f, &cam, rgba, W, H, W * 4));
        assert_ok(flame_render_float(f, &cam, rgbf, W, H, W * 4 * (int32_t)sizeof(float)));
        r.rgba = fnv1a(r.rgba, rgba, W * H * 4);
        r.rgbf = fnv1a(r.rgbf, rgbf, W * H * 4 * sizeof(float));
    }
    assert_ok(flame_state_hash(f, &r.state));
    r.stats.struct_size = sizeof r.stats;
    assert_ok(flame_get_stats(f, &r.stats));
    r.particles = flame_particle_count(f);
    flame_destroy(f);
    free(rgba);
    free(rgbf);
    return r;
}

static void assert_same(const result *a, const result *b, const char *what) {
    if (a->state != b->state || a->rgba != b->rgba || a->rgbf != b->rgbf)
        print_error("%s: state %016llx images %016llx %016llx, one thread gave %016llx %016llx "
                    "%016llx\n", what, (unsigned long long)b->state, (unsigned long long)b->rgba,
                    (unsigned long long)b->rgbf, (unsigned long long)a->state,
                    (unsigned long long)a->rgba, (unsigned long long)a->rgbf);
    assert_true(a->state == b->state);
    assert_true(a->rgba == b->rgba);
    assert_true(a->rgbf == b->rgbf);
    assert_int_equal(a->particles, b->particles);
    /* Everything from force_evaluations on: the work done is the same too. */
    const size_t from = offsetof(flame_stats, force_evaluations);
    assert_memory_equal((const char *)&a->stats + from, (const char *)&b->stats + from,
                        sizeof(flame_stats) - from);
}

/* capacity 0: the default. */
static void check_scene(const char *preset, const char *text, uint32_t capacity, uint32_t min_particles) {
    host h;
    memset(&h, 0, sizeof h);
    const result one = run(preset, text, capacity, POOL, 1, &h);
    assert_true(one.particles >= min_particles);
    const result two = run(preset, text, capacity, POOL, 2, &h);
    assert_same(&one, &two, "2 threads");
    const result three = run(preset, text, capacity, POOL, 3, &h);
    assert_same(&one, &three, "3 threads");
    const result no_spin = run(preset, text, capacity, POOL_NO_SPIN, 2, &h);
    assert_same(&one, &no_spin, "2 threads that never spin");
    const result long_spin = run(preset, text, capacity, POOL_LONG_SPIN, 2, &h);
    assert_same(&one, &long_spin, "2 threads that spin 50 ms");
    const result back = run(preset, text, capacity, BACKWARDS, 5, &h);
    assert_same(&one, &back, "host, ranges backwards");
    assert_true(h.enqueued > 0);
    assert_int_equal(h.finished, 0);
    memset(&h, 0, sizeof h);
    const result deferred = run(preset, text, capacity, DEFERRED, 2, &h);
    assert_same(&one, &deferred, "host, deferred to finish on two threads");
    assert_true(h.enqueued > 0);
    assert_int_equal(h.finished, h.enqueued);
}

static void test_wall_any_threads(void **state) {
    (void)state;
    check_scene("wall", NULL, 0, 400);
}

static void test_big_flame_any_threads(void **state) {
    (void)state;
    check_scene(NULL, big_scene, 0, 10000);
}

/* Bad settings are refused by name and change nothing. */
/* Births and deaths alone (no force), lifetimes jittered, 5x10^4 particles:
 * deaths scattered among the oldest, so that each removal moves more than
 * split_moves survivors and two workers split it by columns
 * (Simulation::pointwise_substep; with a force only in a larger store). */
static const char *const jittered_scene =
    "name = \"jittered\"\n"
    "effects = []\n"
    "[params]\n"
    "emit.rate = 200000.0\n"
    "particle.lifetime = 0.25\n"
    "particle.lifetime_jitter = 0.5\n";

static void test_jittered_flame_any_threads(void **state) {
    (void)state;
    check_scene(NULL, jittered_scene, 65536, 40000);
}

static void test_bad_thread_settings(void **state) {
    (void)state;
    flame_t *f = make("candle", NULL, 0);
    uint32_t got = 0;
    assert_ok(flame_set_threads(f, 2));
    assert_int_equal(flame_set_threads(f, 0), FLAME_ERR_INVALID_ARGUMENT);
    assert_non_null(strstr(flame_last_error(f), "threads = 0"));
    assert_int_equal(flame_set_threads(f, 65), FLAME_ERR_INVALID_ARGUMENT);
    assert_non_null(strstr(flame_last_error(f), "1 .. 64"));
    host h;
    memset(&h, 0, sizeof h);
    assert_int_equal(flame_set_task_callbacks(f, 0, enqueue_backwards, finish_never, &h),
                     FLAME_ERR_INVALID_ARGUMENT);
    assert_non_null(strstr(flame_last_error(f), "worker_count = 0"));
    assert_int_equal(flame_set_task_callbacks(f, 2, NULL, finish_never, &h),
                     FLAME_ERR_INVALID_ARGUMENT);
    assert_non_null(strstr(flame_last_error(f), "enqueue and finish"));
    assert_int_equal(flame_set_task_callbacks(f, 2, enqueue_backwards, NULL, &h),
                     FLAME_ERR_INVALID_ARGUMENT);
    assert_ok(flame_get_threads(f, &got));
    assert_int_equal(got, 2);
    assert_int_equal(flame_get_threads(f, NULL), FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(flame_get_threads(NULL, &got), FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(flame_set_threads(NULL, 2), FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(flame_set_task_callbacks(NULL, 2, enqueue_backwards, finish_never, &h),
                     FLAME_ERR_INVALID_ARGUMENT);
    /* Back to one thread and to the pool again after a host. */
    assert_ok(flame_set_task_callbacks(f, 3, enqueue_backwards, finish_never, &h));
    assert_ok(flame_set_threads(f, 1));
    assert_ok(flame_get_threads(f, &got));
    assert_int_equal(got, 1);
    assert_ok(flame_step(f, 0.5));
    flame_destroy(f);
}

/* The pool's spin (flame_set_thread_spin): 360 us until set, 0 .. 1 s, kept
 * across flame_set_threads and a host's callbacks; bad values refused by
 * name, the setting unchanged. */
static void test_thread_spin_settings(void **state) {
    (void)state;
    flame_t *f = make("candle", NULL, 0);
    double v = -1.0;
    assert_ok(flame_get_thread_spin(f, &v));
    assert_true(v == 360e-6);
    assert_ok(flame_set_thread_spin(f, 0.02));
    assert_ok(flame_set_threads(f, 2));
    assert_ok(flame_get_thread_spin(f, &v));
    assert_true(v == 0.02);
    const double bad[] = {-1e-9, -1.0, 1.0000001, 2.0, NAN, INFINITY, -INFINITY};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        assert_int_equal(flame_set_thread_spin(f, bad[i]), FLAME_ERR_INVALID_ARGUMENT);
        assert_non_null(strstr(flame_last_error(f), "seconds"));
        assert_non_null(strstr(flame_last_error(f), "0 .. 1"));
        assert_ok(flame_get_thread_spin(f, &v));
        assert_true(v == 0.02);
    }
    assert_ok(flame_set_thread_spin(f, 0.0));
    assert_ok(flame_step(f, 0.1));
    assert_ok(flame_set_thread_spin(f, 1.0));
    host h;
    memset(&h, 0, sizeof h);
    assert_ok(flame_set_task_callbacks(f, 2, enqueue_backwards, finish_never, &h));
    assert_ok(flame_set_threads(f, 3));
    assert_ok(flame_get_thread_spin(f, &v));
    assert_true(v == 1.0);
    assert_ok(flame_set_thread_spin(f, 360e-6));  /* the threads need not spin a second at the end */
    assert_ok(flame_step(f, 0.1));
    assert_int_equal(flame_set_thread_spin(NULL, 0.0), FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(flame_get_thread_spin(f, NULL), FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(flame_get_thread_spin(NULL, &v), FLAME_ERR_INVALID_ARGUMENT);
    flame_destroy(f);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bad_thread_settings),
        cmocka_unit_test(test_thread_spin_settings),
        cmocka_unit_test(test_wall_any_threads),
        cmocka_unit_test(test_big_flame_any_threads),
        cmocka_unit_test(test_jittered_flame_any_threads),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
