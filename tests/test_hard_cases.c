/*
 * Hard cases through the public API (docs/hard-cases.md): each test here is an
 * entry of the catalogue, named there as tests/test_hard_cases.c::test_name.
 *
 * Geometry of the model, time, magnitudes, the camera and the image, a long
 * soak of the candle, determinism, and "a refused call changes nothing"
 * checked with flame_state_hash on every entry point.
 *
 * FLAME_SOAK_SUBSTEPS (environment) sets the soak's length in substeps
 * (default 100000; `make soak` runs 1000000).
 */
#define _GNU_SOURCE
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#if defined(__GLIBC__) || defined(__linux__)
#include <malloc.h>
#endif

#include "check.h"
#include "flame3d.h"

#define STEP (1.0 / 24.0)

static const char *g_argv0 = NULL;

/* ---- helpers ------------------------------------------------------------ */

static void assert_contains(const char *haystack, const char *needle) {
    assert_non_null(haystack);
    if (!strstr(haystack, needle)) fail_msg("\"%s\" does not contain \"%s\"", haystack, needle);
}

static flame_t *make(const char *preset, uint64_t seed, uint32_t capacity) {
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.preset = preset;
    cfg.seed = seed;
    cfg.max_particles = capacity;
    flame_t *f = NULL;
    assert_ok(flame_create(&cfg, &f));
    assert_non_null(f);
    return f;
}

static void set(flame_t *f, int32_t p, double v) {
    if (flame_set_param(f, p, v) != FLAME_OK) fail_msg("set %d = %g: %s", p, v, flame_last_error(f));
}

static double get(const flame_t *f, int32_t p) {
    double v = NAN;
    assert_ok(flame_get_param(f, p, &v));
    return v;
}

static uint64_t hash_of(const flame_t *f) {
    uint64_t h = 0;
    assert_ok(flame_state_hash(f, &h));
    return h;
}

static flame_stats stats_of(const flame_t *f) {
    flame_stats s;
    memset(&s, 0, sizeof s);
    s.struct_size = sizeof s;
    assert_ok(flame_get_stats(f, &s));
    return s;
}

static void steps(flame_t *f, int n, double dt) {
    for (int i = 0; i < n; ++i)
        if (flame_step(f, dt) != FLAME_OK) fail_msg("step %d of %g s: %s", i, dt, flame_last_error(f));
}

/* The live particles, malloc'd (3 floats each, then the temperatures). */
typedef struct particles {
    uint32_t n;
    float *pos, *temp;
} particles;

static particles get_particles(const flame_t *f) {
    particles p;
    assert_ok(flame_get_particles(f, NULL, NULL, 0, &p.n));
    p.pos = malloc(sizeof(float) * 3 * (p.n + 1u));
    p.temp = malloc(sizeof(float) * (p.n + 1u));
    assert_non_null(p.pos);
    assert_non_null(p.temp);
    uint32_t m = 0;
    assert_ok(flame_get_particles(f, p.pos, p.temp, p.n, &m));
    assert_int_equal(m, p.n);
    return p;
}

static void free_particles(particles *p) {
    free(p->pos);
    free(p->temp);
}

/* Every position and temperature finite, temperatures >= 0. */
static void assert_particles_finite(const flame_t *f) {
    particles p = get_particles(f);
    for (uint32_t i = 0; i < p.n; ++i) {
        const float *q = p.pos + 3 * i;
        if (!(isfinite(q[0]) && isfinite(q[1]) && isfinite(q[2]) && isfinite(p.temp[i]) &&
              p.temp[i] >= 0.0f))
            fail_msg("particle %u: (%g, %g, %g), e = %g", i, (double)q[0], (double)q[1],
                     (double)q[2], (double)p.temp[i]);
    }
    free_particles(&p);
}

/* The counters agree with each other. */
static void assert_counters_consistent(const flame_t *f) {
    const flame_stats s = stats_of(f);
    assert_int_equal(s.particles, flame_particle_count(f));
    assert_true(s.emitted >= (uint64_t)s.particles + s.dropped);
    assert_int_equal(s.reserved0, 0);
    assert_true(isfinite(s.time) && s.time >= 0.0);
}

static flame_camera look(float ex, float ey, float ez, float tx, float ty, float tz, float ux,
                         float uy, float uz, float fov, float aspect, float zn, float zf) {
    const float eye[3] = {ex, ey, ez}, target[3] = {tx, ty, tz}, up[3] = {ux, uy, uz};
    flame_camera cam;
    if (flame_camera_look_at(&cam, eye, target, up, fov, aspect, zn, zf) != FLAME_OK)
        fail_msg("look_at: %s", flame_last_error(NULL));
    return cam;
}

/* Render w x h into a fresh buffer whose pixels start as (1, 2, 3, 0): a pixel
   the renderer forgot keeps alpha 0 < max(R, G, B). Returns the lit pixels. */
static uint8_t *render(flame_t *f, const flame_camera *cam, int32_t w, int32_t h, int32_t stride,
                       int *lit) {
    const size_t bytes = (size_t)stride * (size_t)h + 64;
    uint8_t *img = malloc(bytes);
    assert_non_null(img);
    for (size_t i = 0; i < bytes; ++i) img[i] = (uint8_t)(i % 4 == 3 ? 0 : 1 + i % 4);
    const uint64_t before = hash_of(f);
    if (flame_render_rgba(f, cam, img, w, h, stride) != FLAME_OK)
        fail_msg("render %dx%d: %s", w, h, flame_last_error(f));
    assert_true(hash_of(f) == before); /* rendering changes no state */
    int n = 0;
    for (int32_t y = 0; y < h; ++y) {
        for (int32_t x = 0; x < w; ++x) {
            const uint8_t *px = img + (size_t)y * (size_t)stride + 4 * (size_t)x;
            uint8_t m = px[0] > px[1] ? px[0] : px[1];
            m = m > px[2] ? m : px[2];
            if (px[3] != m) fail_msg("pixel (%d, %d): alpha %d, max(R,G,B) %d", x, y, px[3], m);
            n += m > 0;
        }
        /* The padding after the row is not the image's. */
        for (size_t b = 4 * (size_t)w; b < (size_t)stride; ++b) {
            const size_t i = (size_t)y * (size_t)stride + b;
            assert_int_equal(img[i], (uint8_t)(i % 4 == 3 ? 0 : 1 + i % 4));
        }
    }
    if (lit) *lit = n;
    return img;
}

/* The mesh for cam: every vertex finite; returns the vertex count. */
static uint32_t mesh_finite(flame_t *f, const flame_camera *cam) {
    uint32_t n = 0;
    assert_ok(flame_build_mesh(f, cam, NULL, 0, &n));
    flame_vertex *v = malloc(sizeof(flame_vertex) * (n + 1u));
    assert_non_null(v);
    uint32_t m = 0;
    assert_ok(flame_build_mesh(f, cam, v, n, &m));
    assert_int_equal(m, n);
    for (uint32_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c)
            assert_true(isfinite(v[i].position[c]) && isfinite(v[i].color[c]) && v[i].color[c] >= 0);
    free(v);
    return n;
}

/* A candle whose forces are all off, emitting from a point at the origin:
   particles that do not move, born 1e-7 s apart. */
static flame_t *still_flame(int n) {
    flame_t *f = make(NULL, 1, 1024);
    set(f, FLAME_PARAM_VORTEX_COUNT, 0);
    set(f, FLAME_PARAM_BUOYANCY_K, 0);
    set(f, FLAME_PARAM_INTERACTION_K, 0);
    set(f, FLAME_PARAM_EMIT_SIZE, 0);
    set(f, FLAME_PARAM_PARTICLE_LIFETIME, 100);
    set(f, FLAME_PARAM_COLOR_THRESHOLD, 1e-9);
    set(f, FLAME_PARAM_RENDER_RADIUS, 0.5);
    set(f, FLAME_PARAM_EMIT_RATE, 1e7);
    assert_ok(flame_reset(f));
    assert_ok(flame_step(f, ((double)n - 0.5) * 1e-7));
    assert_int_equal(flame_particle_count(f), n);
    return f;
}

/* ---- geometry of the model ---------------------------------------------- */

/* A point emitter (emit.size 0) puts every particle on one point: coincident
   pairs add nothing to the interaction (never a NaN), of either sign and at
   its bounds. With the random vortices off, a spreading interaction keeps the
   particles on the vertical line through the emitter (pairs at different
   heights push along it only). A drawing-together one (k < 0) at these
   strengths is unstable under explicit Euler: particles overshoot each other
   and the rounding-level asymmetry of the updraft ring grows, so for k < 0
   only finiteness and the speed bound (|k| (N - 1) + the ring + buoyancy) hold. */
static void test_point_emitter_coincident(void **state) {
    (void)state;
    const double ks[] = {1e3, -1e3, 0.5, -0.5};
    for (size_t i = 0; i < sizeof ks / sizeof ks[0]; ++i) {
        for (int buoyant = 0; buoyant < 2; ++buoyant) {
            flame_t *f = make(NULL, 7, 512);
            set(f, FLAME_PARAM_VORTEX_COUNT, 0);
            set(f, FLAME_PARAM_EMIT_SIZE, 0);
            set(f, FLAME_PARAM_INTERACTION_K, ks[i]);
            set(f, FLAME_PARAM_BUOYANCY_K, buoyant ? 1.4 : 0.0);
            /* The case as written: explicit Euler (the paper's scheme). */
            set(f, FLAME_PARAM_SIM_INTEGRATOR, 0);
            /* The presets' fixed updraft ring turns the flow only off its axis:
               on the axis x = z = 0 its velocity is vertical. */
            assert_ok(flame_reset(f));
            steps(f, 24, STEP);
            particles p = get_particles(f);
            assert_true(p.n > 50);
            for (uint32_t k = 0; k < p.n; ++k) {
                const float *q = p.pos + 3 * k;
                assert_true(isfinite(q[1]));
                /* To rounding: the ring's 8 vortices cancel off-axis only to
                   ~1e-16, relative to the height reached. */
                const float tol = ks[i] > 0 ? 1e-6f + 1e-8f * fabsf(q[1])
                                            : (float)((fabs(ks[i]) * 511 + 8 * 1.2 + 1.4) * 1.0);
                if (!(fabsf(q[0]) <= tol && fabsf(q[2]) <= tol))
                    fail_msg("k = %g, particle %u off the axis: (%g, %g, %g)", ks[i], k,
                             (double)q[0], (double)q[1], (double)q[2]);
            }
            free_particles(&p);
            assert_counters_consistent(f);
            flame_destroy(f);
        }
    }
}

/* vortex.count 4096 with radii 1e4 and speeds at 1e4: every vortex covers every
   particle. Positions stay finite and each step moves a particle by at most
   the speed bound times the step. */
static void test_many_vortices_overlap(void **state) {
    (void)state;
    flame_t *f = make(NULL, 3, 64);
    set(f, FLAME_PARAM_VORTEX_COUNT, 4096);
    set(f, FLAME_PARAM_VORTEX_RADIUS_MAX, 1e4);
    set(f, FLAME_PARAM_VORTEX_RADIUS_MIN, 1e4);
    set(f, FLAME_PARAM_VORTEX_SPEED_MAX, 1e4);
    set(f, FLAME_PARAM_VORTEX_SPEED_MIN, 1e4);
    set(f, FLAME_PARAM_INTERACTION_K, 0);
    set(f, FLAME_PARAM_BUOYANCY_K, 0);
    set(f, FLAME_PARAM_PARTICLE_LIFETIME, 10);
    set(f, FLAME_PARAM_EMIT_RATE, 48);
    assert_ok(flame_reset(f));
    /* 4096 random vortices at 1e4 plus the candle's ring (8 at 1.2). */
    const double bound = 4096 * 1e4 + 8 * 1.2;
    const double dt = 1.0 / 240;
    particles prev = get_particles(f);
    for (int i = 0; i < 12; ++i) {
        steps(f, 1, dt);
        particles p = get_particles(f);
        /* Oldest first; nobody dies in 0.05 s of a 10 s life, so the first
           prev.n particles are the same ones. */
        assert_true(p.n >= prev.n);
        for (uint32_t k = 0; k < prev.n; ++k) {
            double d2 = 0;
            for (int c = 0; c < 3; ++c) {
                assert_true(isfinite(p.pos[3 * k + c]));
                const double d = (double)p.pos[3 * k + c] - (double)prev.pos[3 * k + c];
                d2 += d * d;
            }
            assert_true(sqrt(d2) <= bound * dt * (1 + 1e-6));
        }
        free_particles(&prev);
        prev = p;
    }
    assert_true(prev.n > 0);
    free_particles(&prev);
    assert_counters_consistent(f);
    flame_destroy(f);
}

/* ---- time --------------------------------------------------------------- */

/* dt = 0 (and -0) is a no-op: the state hash is unchanged. */
static void test_dt_zero(void **state) {
    (void)state;
    flame_t *f = make("bonfire", 2, 4096);
    steps(f, 10, STEP);
    const uint64_t h = hash_of(f);
    for (int i = 0; i < 1000; ++i) {
        assert_ok(flame_step(f, 0.0));
        assert_ok(flame_step(f, -0.0));
    }
    assert_true(hash_of(f) == h);
    flame_destroy(f);
}

/* dt = 1e-9: one substep each; time advances by exactly dt; the denormal
   step 5e-324 is a substep too. 10^4 calls of 1e-9 s make 10 us. */
static void test_dt_tiny(void **state) {
    (void)state;
    flame_t *f = make(NULL, 4, 4096);
    steps(f, 24, STEP);
    flame_stats s0 = stats_of(f);
    assert_ok(flame_step(f, 1e-9));
    flame_stats s1 = stats_of(f);
    assert_true(s1.steps == s0.steps + 1);
    assert_true(s1.time == s0.time + 1e-9);
    assert_ok(flame_step(f, 5e-324));
    s1 = stats_of(f);
    assert_true(s1.steps == s0.steps + 2);
    for (int i = 0; i < 10000; ++i) assert_ok(flame_step(f, 1e-9));
    const flame_stats s2 = stats_of(f);
    assert_true(s2.steps == s1.steps + 10000);
    /* The time is a running sum in double: 1e4 additions near t = 1 s round
       by at most half an ulp (1.1e-16) each. */
    assert_near(s2.time - s1.time, 1e-5, 1e4 * 1.2e-16);
    assert_particles_finite(f);
    assert_counters_consistent(f);
    flame_destroy(f);
}

/* A point emitter (emit.size 0) and a denormal step: the particles born in it
   are 1e-319 apart, and the interaction's float frame for a cloud that small
   had an infinite scale (positions NaN after the next step; found by
   fuzz_api). With the interaction exact and by Barnes-Hut, buoyancy on. */
static void test_denormal_step_point_emitter(void **state) {
    (void)state;
    for (int tree = 0; tree < 2; ++tree) {
        flame_t *f = make("candle", 1, 100);
        set(f, FLAME_PARAM_EMIT_SIZE, 0);
        if (tree) set(f, FLAME_PARAM_INTERACTION_THETA, 0.5);
        assert_ok(flame_step(f, 3.2379086165851934e-319));
        assert_ok(flame_step(f, 0.099021911620866029));
        assert_true(flame_particle_count(f) > 1);
        assert_particles_finite(f);
        steps(f, 24, STEP);
        assert_particles_finite(f);
        assert_counters_consistent(f);
        flame_destroy(f);
    }
}

/* Work per call is bounded: a call needing more than 2^20 substeps is refused
   (state unchanged, the message says how to step instead). dt = 1e6 s is
   refused at the default substep, accepted as 10^6 substeps of 1 s when the
   substep allows it, and exactly 2^20 substeps is the most one call takes. */
static void test_dt_huge(void **state) {
    (void)state;
    flame_t *f = make(NULL, 5, 4096);
    steps(f, 12, STEP);
    const uint64_t h = hash_of(f);
    assert_int_equal(flame_step(f, 1e6), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(f), "1048576");
    assert_contains(flame_last_error(f), "sim.max_substep");
    assert_true(hash_of(f) == h);
    assert_int_equal(flame_step(f, DBL_MAX), FLAME_ERR_INVALID_ARGUMENT);
    assert_true(hash_of(f) == h);

    /* 1e6 s in substeps of 1 s: with particle.lifetime 1e-3 s nearly every
       particle is born and dies inside a substep, counted and never stored,
       so each substep is cheap. The random vortices would cap the substep at
       vortex.lifetime_min. */
    set(f, FLAME_PARAM_VORTEX_COUNT, 0);
    set(f, FLAME_PARAM_PARTICLE_LIFETIME, 1e-3);
    set(f, FLAME_PARAM_SIM_MAX_SUBSTEP, 1.0);
    const flame_stats s0 = stats_of(f);
    assert_ok(flame_step(f, 1e6));
    const flame_stats s1 = stats_of(f);
    assert_true(s1.steps == s0.steps + 1000000);
    assert_true(s1.time == s0.time + 1e6);
    /* Births are exact: 192 per second. */
    assert_true(s1.emitted - s0.emitted >= 192000000ull - 1 && s1.emitted - s0.emitted <= 192000000ull + 1);
    assert_particles_finite(f);
    assert_counters_consistent(f);

    /* The boundary: h = 2^-10 s, dt = 1024 s is 2^20 substeps, one more ulp is
       refused. Without births the substeps are cheap. */
    set(f, FLAME_PARAM_EMIT_RATE, 0);
    set(f, FLAME_PARAM_SIM_MAX_SUBSTEP, 0x1p-10);
    steps(f, 1, 2.0); /* let the last particles die */
    const flame_stats s2 = stats_of(f);
    assert_ok(flame_step(f, 1024.0));
    assert_true(stats_of(f).steps == s2.steps + 1048576u);
    const uint64_t h2 = hash_of(f);
    assert_int_equal(flame_step(f, nextafter(1024.0, INFINITY)), FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(f), "1048576");
    assert_true(hash_of(f) == h2);
    flame_destroy(f);
}

/* Calls split at the same substep boundaries give the same flame bit for bit:
   one call of 1 s, two of 0.5 s, 32 of 1/32 s with sim.max_substep = 1/32 all
   have the substeps [i/32, (i+1)/32] (dyadic, so exact). */
static void test_split_same_boundaries(void **state) {
    (void)state;
    const char *presets[] = {"candle", "bonfire"};
    for (int p = 0; p < 2; ++p) {
        flame_t *a = make(presets[p], 9, 4096), *b = make(presets[p], 9, 4096),
                *c = make(presets[p], 9, 4096);
        flame_t *all[3] = {a, b, c};
        for (int i = 0; i < 3; ++i) set(all[i], FLAME_PARAM_SIM_MAX_SUBSTEP, 1.0 / 32);
        for (int round = 0; round < 3; ++round) {
            steps(a, 1, 1.0);
            steps(b, 2, 0.5);
            steps(c, 32, 1.0 / 32);
            assert_true(stats_of(a).steps == 32u * (uint64_t)(round + 1));
            assert_true(hash_of(a) == hash_of(b));
            assert_true(hash_of(a) == hash_of(c));
        }
        assert_true(flame_particle_count(a) > 0);
        for (int i = 0; i < 3; ++i) flame_destroy(all[i]);
    }
}

/* Many tiny calls against one large call of the same total (1 s): the substeps
   differ (24 of 1/24 s against 1024 of 2^-10 s), so positions differ at
   O(h) and the state hash differs; births, deaths and draws are keyed by time
   and identity, so the counts, the emitted and dropped counters, the time and
   every temperature (a function of age and lifetime only) are identical. The
   positions converge at first order toward a fine reference. */
static void test_many_tiny_calls(void **state) {
    (void)state;
    flame_t *big = make(NULL, 12, 4096), *tiny = make(NULL, 12, 4096), *ref = make(NULL, 12, 4096);
    set(ref, FLAME_PARAM_SIM_MAX_SUBSTEP, 0x1p-14);
    steps(big, 1, 1.0);
    steps(tiny, 1024, 0x1p-10);
    steps(ref, 1, 1.0);
    const flame_stats sb = stats_of(big), st = stats_of(tiny), sr = stats_of(ref);
    assert_true(sb.steps == 24 && st.steps == 1024 && sr.steps == 16384);
    assert_true(sb.time == 1.0 && st.time == 1.0 && sr.time == 1.0);
    assert_true(sb.emitted == st.emitted && sb.emitted == sr.emitted);
    assert_true(sb.emitted == 192);
    assert_true(sb.dropped == st.dropped && sb.dropped == 0);
    assert_int_equal(sb.particles, st.particles);
    assert_int_equal(sb.particles, sr.particles);
    assert_true(hash_of(big) != hash_of(tiny));
    particles pb = get_particles(big), pt = get_particles(tiny), pr = get_particles(ref);
    assert_memory_equal(pb.temp, pt.temp, sizeof(float) * pb.n);
    assert_memory_equal(pb.temp, pr.temp, sizeof(float) * pb.n);
    double err_big = 0, err_tiny = 0;
    for (uint32_t i = 0; i < 3 * pb.n; ++i) {
        err_big = fmax(err_big, fabs((double)pb.pos[i] - (double)pr.pos[i]));
        err_tiny = fmax(err_tiny, fabs((double)pt.pos[i] - (double)pr.pos[i]));
    }
    /* h shrinks 42.7x; first order: the error shrinks by about as much. */
    if (!(err_tiny * 8 < err_big && err_big < 1.0))
        fail_msg("max error %g at h = 1/24 s, %g at h = 2^-10 s", err_big, err_tiny);
    free_particles(&pb);
    free_particles(&pt);
    free_particles(&pr);
    flame_destroy(big);
    flame_destroy(tiny);
    flame_destroy(ref);
}

/* Lifetimes at their bounds. particle.lifetime = 1e-3 s (with the largest
   jitter) is far shorter than a substep: particles are born and die inside
   it, counted and never stored, and the count at a frame is exactly the
   particles alive then. 3600 s: nothing dies, the store fills and the rest is
   dropped and counted. vortex.lifetime 1e-3 s caps the substep at 1e-3 s;
   1e6 s makes the random vortices all but fixed. */
static void test_lifetime_bounds(void **state) {
    (void)state;
    flame_t *f = make(NULL, 13, 4096);
    set(f, FLAME_PARAM_PARTICLE_LIFETIME, 1e-3);
    set(f, FLAME_PARAM_PARTICLE_LIFETIME_JITTER, 1.0);
    assert_ok(flame_reset(f));
    for (int i = 0; i < 48; ++i) {
        steps(f, 1, STEP);
        /* Births 1/192 s apart, lives of at most 1.5e-3 s: at most one alive. */
        assert_true(flame_particle_count(f) <= 1);
    }
    /* 48 steps of 1/24 s add up to 2 s and a few ulps: births k / 192 < t. */
    flame_stats s = stats_of(f);
    assert_true(s.emitted >= 384 && s.emitted <= 385 && s.dropped == 0);
    assert_particles_finite(f);
    flame_destroy(f);
    f = make(NULL, 13, 1000);
    set(f, FLAME_PARAM_PARTICLE_LIFETIME, 3600);
    assert_ok(flame_reset(f));
    steps(f, 240, STEP); /* 10 s: 1920 births, room for 1000 */
    s = stats_of(f);
    assert_int_equal(s.particles, 1000);
    assert_true(s.emitted >= 1919 && s.emitted <= 1921 && s.dropped == s.emitted - 1000);
    assert_particles_finite(f);

    /* Vortex lifetimes at their bounds. */
    flame_t *g = make("bonfire", 13, 4096);
    set(g, FLAME_PARAM_VORTEX_LIFETIME_MIN, 1e-3);
    set(g, FLAME_PARAM_VORTEX_LIFETIME_MAX, 1e-3);
    assert_ok(flame_reset(g));
    steps(g, 24, STEP);
    s = stats_of(g);
    assert_true(s.steps == 24 * 42); /* ceil((1/24) / 1e-3) = 42 a step */
    assert_particles_finite(g);
    set(g, FLAME_PARAM_VORTEX_LIFETIME_MAX, 1e6);
    set(g, FLAME_PARAM_VORTEX_LIFETIME_MIN, 1e6);
    assert_ok(flame_reset(g));
    steps(g, 24, STEP);
    assert_true(stats_of(g).steps == 24);
    assert_particles_finite(g);
    assert_counters_consistent(g);
    flame_destroy(g);
    flame_destroy(f);
}

/* A parameter changed between steps, mid-flight: every parameter in turn to
   its minimum, its maximum and back, on a running flame, with a short step
   after each change. Positions stay finite, the counters consistent, and the
   same changes at the same times give the same flame. emit.rate changes at
   the exact time of the call: the next birth is then, at the new rate. */
static void test_param_mid_flight(void **state) {
    (void)state;
    flame_t *a = make("bonfire", 21, 256), *b = make("bonfire", 21, 256);
    flame_t *both[2] = {a, b};
    const int32_t n = flame_param_count();
    for (int k = 0; k < 2; ++k) {
        flame_t *f = both[k];
        steps(f, 12, STEP);
        for (int32_t p = 0; p < n; ++p) {
            const char *name = NULL;
            double lo = 0, hi = 0, def = 0;
            assert_ok(flame_param_info(p, &name, &lo, &hi, &def));
            if (p == FLAME_PARAM_SIM_MAX_SUBSTEP || p == FLAME_PARAM_VORTEX_LIFETIME_MIN ||
                p == FLAME_PARAM_VORTEX_LIFETIME_MAX)
                lo = 1e-3; /* keep the substeps few: the work of one step is bounded */
            if (p == FLAME_PARAM_EMIT_RATE) hi = 1e5;
            const double old = get(f, p);
            const double values[3] = {lo, hi, old};
            for (int v = 0; v < 3; ++v) {
                /* A pair's partner may forbid the value for now: skip it then. */
                if (flame_set_param(f, p, values[v]) != FLAME_OK) continue;
                steps(f, 1, 0.01);
                assert_particles_finite(f);
                assert_counters_consistent(f);
            }
        }
    }
    assert_true(hash_of(a) == hash_of(b));

    /* emit.rate from the time of the change on. */
    flame_t *f = make(NULL, 22, 4096);
    steps(f, 1, 1.0);
    assert_true(stats_of(f).emitted == 192);
    set(f, FLAME_PARAM_EMIT_RATE, 100);
    steps(f, 1, 1.0);
    assert_true(stats_of(f).emitted == 292);
    set(f, FLAME_PARAM_EMIT_RATE, 0);
    steps(f, 4, 0.25);
    assert_true(stats_of(f).emitted == 292);
    set(f, FLAME_PARAM_EMIT_RATE, 1e7);
    assert_ok(flame_step(f, 1e-4)); /* the first birth at the change */
    assert_true(stats_of(f).emitted == 292 + 1000);
    flame_destroy(f);
    flame_destroy(a);
    flame_destroy(b);
}

/* ---- magnitudes --------------------------------------------------------- */

/* The flame far from the origin, put there by flame_set_transform: the
   simulation runs in the flame's (the emitter's) own frame, so the flame is
   the same bit for bit wherever it stands: back at the identity after a run at
   1e6 units, its state hash is that of a flame never moved. What the library
   hands out in world space is float (flame_get_particles, the mesh, and the
   splats the renderer draws): a float's step is 6e-5 at 1e3 units, where the
   output keeps the flame's shape (the image within 2 levels of the one at the
   origin), but 0.0625 at 1e6, more than the candle's width: there the output
   loses the shape (docs/hard-cases.md: known limit, reported). */
static void test_far_from_origin(void **state) {
    (void)state;
    flame_t *a = make(NULL, 71, 4096), *b = make(NULL, 71, 4096);
    const float far[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1e6f, 0, -1e6f, 1};
    assert_ok(flame_set_transform(b, far));
    steps(a, 48, STEP);
    steps(b, 48, STEP);
    /* It renders at 1e6 (the shape is another matter). */
    flame_camera cf;
    assert_ok(flame_default_camera(b, 1.0f, &cf));
    int lit_far = 0;
    free(render(b, &cf, 64, 64, 256, &lit_far));
    mesh_finite(b, &cf);
    assert_ok(flame_set_transform(b, NULL));
    flame_camera c0;
    assert_ok(flame_default_camera(b, 1.0f, &c0));
    int lit_near = 0;
    free(render(b, &c0, 64, 64, 256, &lit_near));
    print_message("lit pixels of the candle at the origin %d, at 1e6 units %d\n", lit_near, lit_far);
    assert_true(hash_of(a) == hash_of(b));

    const float mid[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1e3f, 0, 0, 1};
    assert_ok(flame_set_transform(b, mid));
    particles pa = get_particles(a), pb = get_particles(b);
    assert_int_equal(pa.n, pb.n);
    for (uint32_t i = 0; i < pa.n; ++i) {
        assert_near(pb.pos[3 * i], (double)pa.pos[3 * i] + 1e3, 1.3e-4);
        assert_true(pb.pos[3 * i + 1] == pa.pos[3 * i + 1]);
        assert_true(pb.pos[3 * i + 2] == pa.pos[3 * i + 2]);
    }
    free_particles(&pa);
    free_particles(&pb);
    flame_camera ca, cb;
    assert_ok(flame_default_camera(a, 1.0f, &ca));
    assert_ok(flame_default_camera(b, 1.0f, &cb));
    uint8_t *ia = render(a, &ca, 64, 64, 256, NULL), *ib = render(b, &cb, 64, 64, 256, NULL);
    int worst = 0;
    for (int i = 0; i < 64 * 64 * 4; ++i) {
        const int d = abs((int)ia[i] - (int)ib[i]);
        worst = d > worst ? d : worst;
    }
    if (worst > 2) fail_msg("at 1e3 units the image differs by up to %d levels", worst);
    free(ia);
    free(ib);
    flame_destroy(a);
    flame_destroy(b);
}

/* Particles at capacity for a long time: 60 s of a candle whose mean count
   (80) exceeds its capacity (50). The store fills in every substep (those that
   died in it leave room only at its end, so a frame sees 50 less the deaths
   of the last substep), births beyond it are dropped and counted every
   second, births stay exact (192 a second), nothing overflows. */
static void test_at_capacity_long(void **state) {
    (void)state;
    flame_t *f = make(NULL, 31, 50);
    uint64_t dropped = 0, dropped_second = 0;
    double mean = 0;
    for (int i = 1; i <= 60 * 24; ++i) {
        steps(f, 1, STEP);
        const flame_stats s = stats_of(f);
        assert_true(s.particles <= 50);
        if (i > 24) assert_true(s.particles >= 30);
        mean += s.particles;
        assert_true(s.dropped >= dropped);
        dropped = s.dropped;
        if (i % 24 == 0 && i > 24) {
            assert_true(dropped > dropped_second);
            dropped_second = dropped;
        } else if (i == 24) {
            dropped_second = dropped;
        }
        assert_true(s.emitted >= (uint64_t)s.particles + s.dropped);
        if (i % 24 == 0) {
            /* Births k / 192 < t, with t a sum of steps of 1/24 s (a few ulps off). */
            const uint64_t want = 192u * (uint64_t)(i / 24);
            assert_true(s.emitted + 1 >= want && s.emitted <= want + 1);
            assert_particles_finite(f);
        }
    }
    mean /= 60 * 24;
    assert_true(mean > 40);
    assert_true(dropped > 1000);
    flame_destroy(f);
}

/* ---- camera and image --------------------------------------------------- */

/* The camera inside the flame: at its heart, looking every way, with a near
   plane of 1e-3 and of 1e-30. Splats behind the eye or nearer than the near
   plane are left out; the rest is drawn; nothing is NaN. */
static void test_camera_inside_flame(void **state) {
    (void)state;
    flame_t *f = make(NULL, 41, 4096);
    steps(f, 48, STEP);
    const float dirs[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 0, 1}, {0, 0, -1}, {0.3f, 1, 0}, {0, -1, 0.2f}};
    const float nears[2] = {1e-3f, 1e-30f};
    int lit_total = 0;
    for (int d = 0; d < 6; ++d) {
        /* An up vector across the view direction. */
        const float uy = fabsf(dirs[d][1]) > 0.5f ? 0.0f : 1.0f, uz = 1.0f - uy;
        for (int k = 0; k < 2; ++k) {
            const flame_camera cam = look(0, 0.3f, 0, dirs[d][0], 0.3f + dirs[d][1], dirs[d][2], 0,
                                          uy, uz, 90, 1, nears[k], 100);
            int lit = 0;
            free(render(f, &cam, 48, 48, 48 * 4, &lit));
            mesh_finite(f, &cam);
            lit_total += lit;
        }
    }
    assert_true(lit_total > 0);
    flame_destroy(f);
}

/* The eye exactly at a particle: that particle's splat is at depth 0, in front
   of no near plane, and is left out (no division by its zero depth). */
static void test_camera_at_particle(void **state) {
    (void)state;
    flame_t *f = still_flame(5); /* every particle exactly at the origin */
    const flame_camera cam = look(0, 0, 0, 0, 0, -1, 0, 1, 0, 60, 1, 0.01f, 100);
    int lit = -1;
    free(render(f, &cam, 32, 32, 32 * 4, &lit));
    assert_int_equal(lit, 0);
    assert_int_equal(mesh_finite(f, &cam), 0);
    /* Step back and it is drawn. */
    const flame_camera back = look(0, 0, 2, 0, 0, -1, 0, 1, 0, 60, 1, 0.01f, 100);
    free(render(f, &back, 32, 32, 32 * 4, &lit));
    assert_true(lit > 0);
    flame_destroy(f);

    /* A live candle, the eye at one of its particles. */
    f = make(NULL, 42, 4096);
    steps(f, 30, STEP);
    particles p = get_particles(f);
    assert_true(p.n > 10);
    const float *q = p.pos + 3 * (p.n / 2);
    const flame_camera at = look(q[0], q[1], q[2], q[0], q[1] + 1, q[2] + 1, 0, 1, 0, 90, 1, 1e-4f, 10);
    free(render(f, &at, 40, 40, 160, NULL));
    mesh_finite(f, &at);
    free_particles(&p);
    flame_destroy(f);
}

/* Looking straight along the up vector is refused: the view's right axis is
   up x forward, which vanishes (flame_camera_look_at says "up must be ... not
   parallel to target - eye"); the camera is left untouched. The same view with
   another up works and sees the flame from below. */
static void test_camera_looking_up(void **state) {
    (void)state;
    const float eye[3] = {0, -2, 0}, above[3] = {0, 0.45f, 0}, below[3] = {0, -5, 0};
    const float ups[3][3] = {{0, 1, 0}, {0, -1, 0}, {0, 1e-3f, 0}};
    flame_camera cam, pattern;
    memset(&pattern, 0x5A, sizeof pattern);
    for (int u = 0; u < 3; ++u) {
        for (int t = 0; t < 2; ++t) {
            cam = pattern;
            assert_int_equal(flame_camera_look_at(&cam, eye, t ? above : below, ups[u], 45, 1, 0.1f, 100),
                             FLAME_ERR_INVALID_ARGUMENT);
            assert_contains(flame_last_error(NULL), "parallel");
            assert_memory_equal(&cam, &pattern, sizeof cam);
        }
    }
    flame_t *f = make(NULL, 43, 4096);
    steps(f, 24, STEP);
    const float other[3] = {0, 0, -1};
    assert_ok(flame_camera_look_at(&cam, eye, above, other, 45, 1, 0.1f, 100));
    int lit = 0;
    free(render(f, &cam, 32, 32, 128, &lit));
    assert_true(lit > 0);
    /* Nearly parallel is fine. */
    const float tilted[3] = {1e-3f, 1, 0};
    assert_ok(flame_camera_look_at(&cam, eye, above, tilted, 45, 1, 0.1f, 100));
    free(render(f, &cam, 32, 32, 128, NULL));
    flame_destroy(f);
}

/* The near plane crossing triangles. A look-at camera's fans face it at one
   depth, so the near plane takes a fan whole or not at all; a caller's own
   (sheared) view matrix tilts the fans so that the near plane cuts through
   them: they are clipped, drawn in part, deterministically, with no NaN. */
static void test_near_plane_crossing(void **state) {
    (void)state;
    flame_t *f = still_flame(3);
    set(f, FLAME_PARAM_RENDER_RADIUS, 1.0);
    flame_camera cam = look(0, 0, 1, 0, 0, 0, 0, 1, 0, 90, 1, 0.5f, 100);
    int lit_whole = 0;
    free(render(f, &cam, 64, 64, 256, &lit_whole));
    assert_true(lit_whole > 0);
    /* Shear: eye depth grows with x, so the rim at x = +1 is at depth 2 and
       the rim at x = -1 at depth 0, behind the near plane at 0.5. */
    cam.view[0 * 4 + 2] = -1.0f; /* column 0, row 2: z_eye -= x */
    int lit_cut = 0;
    uint8_t *a = render(f, &cam, 64, 64, 256, &lit_cut);
    uint8_t *b = render(f, &cam, 64, 64, 256, NULL);
    assert_memory_equal(a, b, 64 * 256);
    assert_true(lit_cut > 0);
    mesh_finite(f, &cam);
    free(a);
    free(b);
    flame_destroy(f);
}

/* fov near 0 and near 180: both work and render; the smallest fov whose
   matrices fit in float works too, a smaller one is refused. */
static void test_fov_extremes(void **state) {
    (void)state;
    flame_t *f = make(NULL, 44, 4096);
    steps(f, 24, STEP);
    const float fovs[] = {1e-3f, 1e-6f, 179.9f, nextafterf(180.0f, 0.0f)};
    for (size_t i = 0; i < sizeof fovs / sizeof fovs[0]; ++i) {
        const flame_camera cam = look(0, 0.45f, 2.2f, 0, 0.45f, 0, 0, 1, 0, fovs[i], 1, 0.1f, 100);
        int lit = 0;
        free(render(f, &cam, 32, 32, 128, &lit));
        mesh_finite(f, &cam);
    }
    const float eye[3] = {0, 0, 1}, target[3] = {0, 0, 0}, up[3] = {0, 1, 0};
    flame_camera cam;
    assert_int_equal(flame_camera_look_at(&cam, eye, target, up, 1e-37f, 1, 0.1f, 100),
                     FLAME_ERR_INVALID_ARGUMENT);
    assert_contains(flame_last_error(NULL), "overflow");
    flame_destroy(f);
}

/* 1x1, 16384x16 and 16x16384 images, and strides wider than the row (odd, and
   three rows wide): every pixel written, the padding untouched, the pixels
   the same as with a tight stride. */
static void test_image_shapes(void **state) {
    (void)state;
    flame_t *f = make(NULL, 45, 4096);
    steps(f, 24, STEP);
    flame_camera cam;
    assert_ok(flame_default_camera(f, 1.0f, &cam));
    int lit = 0;
    free(render(f, &cam, 1, 1, 4, &lit));
    assert_int_equal(lit, 1); /* the view's centre is in the flame */
    free(render(f, &cam, 1, 1, 4096, &lit));
    assert_int_equal(lit, 1);

    const int32_t shapes[2][2] = {{16384, 16}, {16, 16384}};
    for (int s = 0; s < 2; ++s) {
        const int32_t w = shapes[s][0], h = shapes[s][1];
        assert_ok(flame_default_camera(f, (float)w / (float)h, &cam));
        free(render(f, &cam, w, h, 4 * w, &lit));
        assert_true(lit > 0);
    }
    const int32_t w = 37, h = 23;
    assert_ok(flame_default_camera(f, (float)w / (float)h, &cam));
    uint8_t *tight = render(f, &cam, w, h, 4 * w, &lit);
    assert_true(lit > 0);
    const int32_t strides[] = {4 * w + 1, 4 * w + 13, 3 * 4 * w};
    for (size_t i = 0; i < sizeof strides / sizeof strides[0]; ++i) {
        uint8_t *wide = render(f, &cam, w, h, strides[i], NULL);
        for (int32_t y = 0; y < h; ++y)
            assert_memory_equal(wide + (size_t)y * (size_t)strides[i], tight + (size_t)y * 4 * (size_t)w,
                                4 * (size_t)w);
        free(wide);
    }
    free(tight);
    flame_destroy(f);
}

/* ---- long runs ---------------------------------------------------------- */

static size_t heap_in_use(void) {
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
    const struct mallinfo2 m = mallinfo2();
    return m.uordblks + m.hblkhd;
#else
    return 0;
#endif
}

/* The soak: the candle with sim.max_substep = 2^-13 s (1.2e-4 s, dyadic so
   that the times are exact) for at least FLAME_SOAK_SUBSTEPS substeps
   (default 10^5, 12 s; `make soak` runs 10^6, 122 s), in calls of 0.25 s
   (2048 substeps, well under 2^20). The heap in use (glibc's mallinfo2, the
   process's own count; vacuous under AddressSanitizer, whose allocator it
   does not see) is the same after as before: nothing is allocated for good,
   and test_hard_internals counts every allocation; the particle count is
   stationary at rate x lifetime = 80; no NaN; the counters exact: 2048
   substeps and 48 births a call, the time an exact multiple of 0.25 s. */
static void test_soak_candle(void **state) {
    (void)state;
    long substeps = 100000;
    const char *env = getenv("FLAME_SOAK_SUBSTEPS");
    if (env && *env) substeps = strtol(env, NULL, 10);
    assert_true(substeps >= 10000);
    const long calls = (substeps + 2047) / 2048;
    flame_t *f = make(NULL, 51, 4096);
    set(f, FLAME_PARAM_SIM_MAX_SUBSTEP, 0x1p-13);
    steps(f, 4, 0.25); /* one second of warm-up: the count reaches its level */
    float *pos = malloc(sizeof(float) * 3 * 4096), *temp = malloc(sizeof(float) * 4096);
    double *counts = malloc(sizeof(double) * (size_t)calls);
    assert_non_null(pos);
    assert_non_null(temp);
    assert_non_null(counts);
    const size_t heap_before = heap_in_use();
    flame_stats prev = stats_of(f);
    for (long c = 0; c < calls; ++c) {
        if (flame_step(f, 0.25) != FLAME_OK) fail_msg("call %ld: %s", c, flame_last_error(f));
        flame_stats s;
        memset(&s, 0, sizeof s);
        s.struct_size = sizeof s;
        assert_int_equal(flame_get_stats(f, &s), FLAME_OK);
        if (s.steps != prev.steps + 2048 || s.emitted != prev.emitted + 48 ||
            s.time != prev.time + 0.25 || s.dropped != 0 || s.particles > 400)
            fail_msg("call %ld: steps %llu, emitted %llu, time %.17g, dropped %llu, particles %u", c,
                     (unsigned long long)s.steps, (unsigned long long)s.emitted, s.time,
                     (unsigned long long)s.dropped, s.particles);
        uint32_t n = 0;
        assert_int_equal(flame_get_particles(f, pos, temp, 4096, &n), FLAME_OK);
        for (uint32_t i = 0; i < n; ++i)
            if (!(isfinite(pos[3 * i]) && isfinite(pos[3 * i + 1]) && isfinite(pos[3 * i + 2]) &&
                  isfinite(temp[i])))
                fail_msg("call %ld: particle %u is not finite", c, i);
        counts[c] = n;
        prev = s;
    }
    const size_t heap_after = heap_in_use();
    if (heap_after != heap_before)
        fail_msg("heap in use %zu bytes before the soak, %zu after", heap_before, heap_after);
    assert_true(prev.steps == 2048u * (uint64_t)(calls + 4));
    assert_true(prev.time == 0.25 * (double)(calls + 4));
    /* Stationary: each half's mean within 10% of 80. */
    double m[2] = {0, 0};
    for (long c = 0; c < calls; ++c) m[c >= calls / 2] += counts[c];
    m[0] /= (double)(calls / 2);
    m[1] /= (double)(calls - calls / 2);
    print_message("soak: %ld substeps, mean particles %.2f then %.2f\n", 2048 * calls, m[0], m[1]);
    assert_near(m[0], 80.0, 8.0);
    assert_near(m[1], 80.0, 8.0);
    free(pos);
    free(temp);
    free(counts);
    flame_destroy(f);
}

/* ---- determinism -------------------------------------------------------- */

/* The scenario whose hash is compared across processes and threads. */
static uint64_t scenario_hash(uint64_t seed) {
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.seed = seed;
    cfg.preset = "bonfire";
    flame_t *f = NULL;
    if (flame_create(&cfg, &f) != FLAME_OK) return 0;
    for (int i = 0; i < 48; ++i) flame_step(f, i % 2 ? STEP : 0.017);
    flame_set_param(f, FLAME_PARAM_VORTEX_COUNT, 40);
    for (int i = 0; i < 12; ++i) flame_step(f, STEP);
    uint64_t h = 0;
    flame_state_hash(f, &h);
    flame_destroy(f);
    return h;
}

#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 34))
#define HARD_THREADS 1
#include <pthread.h>
typedef struct hash_job {
    uint64_t seed, hash;
} hash_job;
static void *hash_thread(void *arg) {
    hash_job *j = arg;
    j->hash = scenario_hash(j->seed);
    return NULL;
}
#endif

/* The same seed gives the same state hash in another process (a new address
   space: this binary run again with --print-hash), on other threads at once,
   and another seed another hash. The library has no threads of its own yet,
   so "across thread counts" is across the caller's threads. */
static void test_same_seed_same_hash(void **state) {
    (void)state;
    const uint64_t h1 = scenario_hash(1), h2 = scenario_hash(2);
    assert_true(h1 != 0 && h1 != h2);
    assert_true(scenario_hash(1) == h1);
    if (g_argv0) {
        char cmd[4096];
        snprintf(cmd, sizeof cmd, "'%s' --print-hash", g_argv0);
        for (int run = 0; run < 2; ++run) {
            FILE *p = popen(cmd, "r");
            assert_non_null(p);
            unsigned long long a = 0, b = 0;
            assert_int_equal(fscanf(p, "%llx %llx", &a, &b), 2);
            assert_int_equal(pclose(p), 0);
            assert_true(a == h1 && b == h2);
        }
    }
#ifdef HARD_THREADS
    hash_job jobs[4];
    pthread_t th[4];
    for (int i = 0; i < 4; ++i) {
        jobs[i].seed = (uint64_t)(1 + i % 2);
        jobs[i].hash = 0;
        assert_int_equal(pthread_create(&th[i], NULL, hash_thread, &jobs[i]), 0);
    }
    for (int i = 0; i < 4; ++i) {
        assert_int_equal(pthread_join(th[i], NULL), 0);
        assert_true(jobs[i].hash == (i % 2 ? h2 : h1));
    }
#endif
}

/* ---- bad input: the flame unchanged, by its state hash ------------------ */

/* tests/test_api.c and tests/test_params.c try every bad input and check the
   message and the observable state; here each refused call of every entry
   point that takes a flame, and every successful call that only reads, must
   leave the state hash (the vortex field and the emitter included) as it was. */
static void test_refusals_keep_hash(void **state) {
    (void)state;
    flame_t *f = make("bonfire", 61, 4096);
    steps(f, 20, STEP);
    const uint64_t h = hash_of(f);
#define UNCHANGED(call)                                                        \
    do {                                                                       \
        (void)(call);                                                          \
        if (hash_of(f) != h) fail_msg("%s changed the flame", #call);          \
    } while (0)
#define REFUSED(call)                                                          \
    do {                                                                       \
        if ((call) == FLAME_OK) fail_msg("%s was accepted", #call);            \
        if (hash_of(f) != h) fail_msg("%s changed the flame", #call);          \
    } while (0)
    const double bad_dt[] = {NAN, INFINITY, -INFINITY, -1e-300, -1.0, 1e300, DBL_MAX};
    for (size_t i = 0; i < sizeof bad_dt / sizeof bad_dt[0]; ++i) REFUSED(flame_step(f, bad_dt[i]));
    const int32_t n = flame_param_count();
    const double bad_v[] = {NAN, -NAN, INFINITY, -INFINITY, -1e300, 1e300, 0.5};
    for (int32_t p = -2; p < n + 2; ++p) {
        for (size_t i = 0; i < sizeof bad_v / sizeof bad_v[0]; ++i) {
            const flame_result r = flame_set_param(f, p, bad_v[i]);
            if (r == FLAME_OK) {
                /* 0.5 is valid for some: put the old value back and go on. */
                flame_destroy(f);
                f = make("bonfire", 61, 4096);
                steps(f, 20, STEP);
                assert_true(hash_of(f) == h);
                continue;
            }
            if (hash_of(f) != h) fail_msg("set_param(%d, %g) changed the flame", p, bad_v[i]);
        }
        double v = 0;
        if (p < 0 || p >= n) REFUSED(flame_get_param(f, p, &v));
        else REFUSED(flame_get_param(f, p, NULL));
    }
    /* min > max in a pair. */
    REFUSED(flame_set_param(f, FLAME_PARAM_VORTEX_RADIUS_MIN, 1e4));
    REFUSED(flame_set_param(f, FLAME_PARAM_VORTEX_SPEED_MAX, 0.0));
    REFUSED(flame_set_param(f, FLAME_PARAM_VORTEX_LIFETIME_MAX, 1e-3));

    flame_camera cam, nan_cam;
    assert_ok(flame_default_camera(f, 1.0f, &cam));
    nan_cam = cam;
    nan_cam.proj[5] = NAN;
    static uint8_t img[64 * 64 * 4];
    REFUSED(flame_render_rgba(f, NULL, img, 64, 64, 256));
    REFUSED(flame_render_rgba(f, &cam, NULL, 64, 64, 256));
    REFUSED(flame_render_rgba(f, &nan_cam, img, 64, 64, 256));
    REFUSED(flame_render_rgba(f, &cam, img, 0, 64, 256));
    REFUSED(flame_render_rgba(f, &cam, img, 64, -1, 256));
    REFUSED(flame_render_rgba(f, &cam, img, 64, 64, 255));
    REFUSED(flame_render_rgba(f, &cam, img, 65537, 1, INT32_MAX));
    REFUSED(flame_render_rgba(f, &cam, img, 65536, 65536, INT32_MAX));
    uint32_t count = 0;
    flame_vertex few[3];
    REFUSED(flame_build_mesh(f, NULL, NULL, 0, &count));
    REFUSED(flame_build_mesh(f, &cam, NULL, 0, NULL));
    REFUSED(flame_build_mesh(f, &nan_cam, NULL, 0, &count));
    REFUSED(flame_build_mesh(f, &cam, few, 3, &count));
    float pos[3], temp[1];
    REFUSED(flame_get_particles(f, pos, temp, 1, &count));
    REFUSED(flame_get_particles(f, pos, temp, 1, NULL));
    flame_stats st;
    memset(&st, 0, sizeof st);
    REFUSED(flame_get_stats(f, &st));
    st.struct_size = UINT32_MAX;
    REFUSED(flame_get_stats(f, &st));
    REFUSED(flame_get_stats(f, NULL));
    REFUSED(flame_default_camera(f, NAN, &cam));
    REFUSED(flame_default_camera(f, -1.0f, &cam));
    REFUSED(flame_default_camera(f, 1.0f, NULL));
    REFUSED(flame_state_hash(f, NULL));

    /* Successful calls that only read. */
    UNCHANGED(flame_render_rgba(f, &cam, img, 64, 64, 256));
    UNCHANGED(flame_build_mesh(f, &cam, NULL, 0, &count));
    UNCHANGED(flame_get_particles(f, NULL, NULL, 0, &count));
    UNCHANGED(flame_particle_count(f));
    st.struct_size = sizeof st;
    UNCHANGED(flame_get_stats(f, &st));
    UNCHANGED(flame_default_camera(f, 2.0f, &cam));
    UNCHANGED(flame_last_error(f));
    double v = 0;
    UNCHANGED(flame_get_param(f, FLAME_PARAM_BUOYANCY_K, &v));
    /* Setting a parameter to its current value is a no-op too, except
       emit.rate: a set restarts the emission schedule at the call's time
       (the next birth is then), whatever the value (docs/hard-cases.md). */
    UNCHANGED(flame_set_param(f, FLAME_PARAM_BUOYANCY_K, v));
    /* And a refused flame_create touches no other flame. */
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.struct_size = 1;
    flame_t *g = NULL;
    REFUSED(flame_create(&cfg, &g));
    assert_null(g);
#undef UNCHANGED
#undef REFUSED
    flame_destroy(f);
}

/* A config from an older caller: struct_size covers the 0.1 fields only
   (preset is the last, 24 bytes on LP64); whatever lies beyond is not read
   and the newer fields take their defaults. The copy in a heap block of
   exactly that size lets AddressSanitizer catch a read past it. */
static void test_config_older_size(void **state) {
    (void)state;
    const size_t size_0_1 = offsetof(flame_config, preset) + sizeof(const char *);
    flame_config full;
    flame_config_init(&full);
    full.seed = 77;
    full.preset = "bonfire";
    full.max_particles = 999;
    full.struct_size = (uint32_t)size_0_1;
    unsigned char *old = malloc(size_0_1);
    assert_non_null(old);
    memcpy(old, &full, size_0_1);
    full.struct_size = sizeof full;
    flame_t *a = NULL, *b = NULL;
    assert_ok(flame_create((const flame_config *)(void *)old, &a));
    assert_ok(flame_create(&full, &b));
    steps(a, 24, STEP);
    steps(b, 24, STEP);
    assert_true(hash_of(a) == hash_of(b));
    free(old);
    flame_destroy(a);
    flame_destroy(b);
}

int main(int argc, char **argv) {
    if (argc > 1 && strcmp(argv[1], "--print-hash") == 0) {
        printf("%llx %llx\n", (unsigned long long)scenario_hash(1),
               (unsigned long long)scenario_hash(2));
        return 0;
    }
    g_argv0 = argc > 0 ? argv[0] : NULL;
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_point_emitter_coincident),
        cmocka_unit_test(test_many_vortices_overlap),
        cmocka_unit_test(test_dt_zero),
        cmocka_unit_test(test_dt_tiny),
        cmocka_unit_test(test_dt_huge),
        cmocka_unit_test(test_denormal_step_point_emitter),
        cmocka_unit_test(test_split_same_boundaries),
        cmocka_unit_test(test_many_tiny_calls),
        cmocka_unit_test(test_lifetime_bounds),
        cmocka_unit_test(test_param_mid_flight),
        cmocka_unit_test(test_far_from_origin),
        cmocka_unit_test(test_at_capacity_long),
        cmocka_unit_test(test_camera_inside_flame),
        cmocka_unit_test(test_camera_at_particle),
        cmocka_unit_test(test_camera_looking_up),
        cmocka_unit_test(test_near_plane_crossing),
        cmocka_unit_test(test_fov_extremes),
        cmocka_unit_test(test_image_shapes),
        cmocka_unit_test(test_soak_candle),
        cmocka_unit_test(test_same_seed_same_hash),
        cmocka_unit_test(test_refusals_keep_hash),
        cmocka_unit_test(test_config_older_size),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
