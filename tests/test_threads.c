/*
 * The thread rule of flame3d.h: different handles may be used from different
 * threads at once. Four flames (candles and bonfires, two of them identical)
 * are created, stepped, re-parameterised, refused bad input and rendered
 * from four threads released together; the state hash, a hash of every
 * image and the error messages must equal the same work done serially.
 *
 * ctest runs this twice: against the shared library (threads) and as one
 * executable with the library's sources, both built with
 * -fsanitize=thread (threads_tsan), where any data race between the handles
 * (hidden shared state, a static scratch buffer) is reported and fails.
 */
#define _POSIX_C_SOURCE 200809L /* pthread_barrier_t */
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "flame3d.h"

#define NJOBS 4
#define STEPS 48
#define W 48
#define H 40

typedef struct job {
    /* input */
    int index;
    const char *preset;
    uint64_t seed;
    /* output */
    uint64_t state_hash;
    uint64_t image_hash; /* FNV-1a over every frame's bytes */
    uint32_t particles;
    char set_error[256];    /* flame_last_error(f) after a refused set_param */
    char create_error[256]; /* flame_last_error(NULL) after a refused create */
    char failure[768];      /* "" when every call did as expected */
} job;

static pthread_barrier_t start;

static uint64_t fnv1a(uint64_t h, const uint8_t *p, size_t n) {
    for (size_t i = 0; i < n; ++i) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

#define JOB_REQUIRE(j, cond, ...)                                       \
    do {                                                                \
        if (!(cond)) {                                                  \
            snprintf((j)->failure, sizeof (j)->failure, __VA_ARGS__);   \
            goto done;                                                  \
        }                                                               \
    } while (0)

/* The work of one thread; only this job's handle is touched. */
static void run_job(job *j) {
    uint8_t *rgba = malloc(W * H * 4);
    flame_t *f = NULL;
    j->failure[0] = '\0';
    j->image_hash = 0xcbf29ce484222325ull;
    JOB_REQUIRE(j, rgba != NULL, "out of memory");

    /* A refused creation: its message is this thread's own. */
    char bad[64];
    snprintf(bad, sizeof bad, "no-such-preset-%d", j->index);
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.preset = bad;
    JOB_REQUIRE(j, flame_create(&cfg, &f) == FLAME_ERR_NOT_FOUND, "bad preset accepted");
    snprintf(j->create_error, sizeof j->create_error, "%s", flame_last_error(NULL));
    JOB_REQUIRE(j, strstr(j->create_error, bad) != NULL, "create message \"%s\" lacks \"%s\"",
                j->create_error, bad);

    cfg.preset = j->preset;
    cfg.seed = j->seed;
    JOB_REQUIRE(j, flame_create(&cfg, &f) == FLAME_OK, "create: %s", flame_last_error(NULL));
    flame_camera cam;
    JOB_REQUIRE(j, flame_default_camera(f, (float)W / H, &cam) == FLAME_OK, "camera: %s",
                flame_last_error(f));

    for (int s = 0; s < STEPS; ++s) {
        if (s == STEPS / 2) {
            /* Change the physics half way, and have a change refused. */
            JOB_REQUIRE(j, flame_set_param(f, FLAME_PARAM_BUOYANCY_K, 2.0 + (double)j->seed) == FLAME_OK,
                        "set buoyancy.k: %s", flame_last_error(f));
            const double too_big = 1e9 + j->index;
            JOB_REQUIRE(j, flame_set_param(f, FLAME_PARAM_BUOYANCY_K, too_big) ==
                               FLAME_ERR_INVALID_ARGUMENT, "buoyancy.k = 1e9 accepted");
            snprintf(j->set_error, sizeof j->set_error, "%s", flame_last_error(f));
        }
        JOB_REQUIRE(j, flame_step(f, 1.0 / 24.0) == FLAME_OK, "step: %s", flame_last_error(f));
        JOB_REQUIRE(j, flame_render_rgba(f, &cam, rgba, W, H, W * 4) == FLAME_OK, "render: %s",
                    flame_last_error(f));
        j->image_hash = fnv1a(j->image_hash, rgba, W * H * 4);
    }
    JOB_REQUIRE(j, flame_state_hash(f, &j->state_hash) == FLAME_OK, "hash: %s",
                flame_last_error(f));
    j->particles = flame_particle_count(f);
done:
    flame_destroy(f);
    free(rgba);
}

static void *thread_main(void *arg) {
    pthread_barrier_wait(&start); /* all four begin together */
    run_job((job *)arg);
    return NULL;
}

static void init_jobs(job *jobs) {
    static const char *const presets[NJOBS] = {"candle", "bonfire", "candle", "candle"};
    static const uint64_t seeds[NJOBS] = {1, 2, 3, 1}; /* jobs 0 and 3 are the same flame */
    memset(jobs, 0, NJOBS * sizeof *jobs);
    for (int i = 0; i < NJOBS; ++i) {
        jobs[i].index = i;
        jobs[i].preset = presets[i];
        jobs[i].seed = seeds[i];
    }
}

static void test_parallel_equals_serial(void **state) {
    (void)state;
    job serial[NJOBS], parallel[NJOBS];
    init_jobs(serial);
    init_jobs(parallel);

    for (int i = 0; i < NJOBS; ++i) {
        run_job(&serial[i]);
        if (serial[i].failure[0]) print_error("serial job %d: %s\n", i, serial[i].failure);
        assert_string_equal(serial[i].failure, "");
        assert_true(serial[i].particles > 0);
    }

    pthread_t threads[NJOBS];
    assert_int_equal(pthread_barrier_init(&start, NULL, NJOBS), 0);
    for (int i = 0; i < NJOBS; ++i)
        assert_int_equal(pthread_create(&threads[i], NULL, thread_main, &parallel[i]), 0);
    for (int i = 0; i < NJOBS; ++i) assert_int_equal(pthread_join(threads[i], NULL), 0);
    pthread_barrier_destroy(&start);

    for (int i = 0; i < NJOBS; ++i) {
        if (parallel[i].failure[0]) print_error("thread %d: %s\n", i, parallel[i].failure);
        assert_string_equal(parallel[i].failure, "");
        if (parallel[i].state_hash != serial[i].state_hash ||
            parallel[i].image_hash != serial[i].image_hash)
            print_error("job %d (%s, seed %llu): thread gave state %016llx images %016llx, "
                        "serial gave %016llx %016llx\n", i, serial[i].preset,
                        (unsigned long long)serial[i].seed,
                        (unsigned long long)parallel[i].state_hash,
                        (unsigned long long)parallel[i].image_hash,
                        (unsigned long long)serial[i].state_hash,
                        (unsigned long long)serial[i].image_hash);
        assert_true(parallel[i].state_hash == serial[i].state_hash);
        assert_true(parallel[i].image_hash == serial[i].image_hash);
        assert_int_equal(parallel[i].particles, serial[i].particles);
        /* Each thread saw its own messages, not another's. */
        assert_string_equal(parallel[i].set_error, serial[i].set_error);
        assert_string_equal(parallel[i].create_error, serial[i].create_error);
    }
    /* The jobs differ where their inputs do, and agree where they do not. */
    assert_true(serial[0].state_hash == serial[3].state_hash);
    assert_true(serial[0].image_hash == serial[3].image_hash);
    assert_true(serial[0].state_hash != serial[2].state_hash);
    assert_true(serial[0].image_hash != serial[1].image_hash);
    assert_string_not_equal(serial[0].create_error, serial[1].create_error);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_parallel_equals_serial),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
