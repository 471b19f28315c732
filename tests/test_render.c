/* The renderer through the public API (MODEL.md section 4): splats facing the
 * camera, added up with no depth test, and the mesh they are made of. */
#include <flame3d.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"

enum { W = 64, H = 64 };

static void set(flame_t *f, const char *name, double v) {
    int32_t id;
    assert_ok(flame_param_find(name, &id));
    assert_ok(flame_set_param(f, id, v));
}

/* A candle with the random vortices, buoyancy and interaction off and a point
 * emitter at the origin: n particles born 1e-7 s apart, so that even the
 * preset's updraft has moved them by about 1e-7 units (1e-5 pixel), all with
 * colour exactly C_max (the threshold is tiny). */
static flame_t *still_particles(int n) {
    flame_t *f = NULL;
    assert_ok(flame_create(NULL, &f));
    set(f, "vortex.count", 0);
    set(f, "buoyancy.k", 0);
    set(f, "interaction.k", 0);
    set(f, "emit.size", 0);
    set(f, "particle.lifetime", 100);
    set(f, "particle.lifetime_jitter", 0);
    set(f, "temperature.curve", 0);
    set(f, "color.threshold", 1e-9);
    set(f, "color.r", 0.4);
    set(f, "color.g", 0.3);
    set(f, "color.b", 0.2);
    set(f, "render.radius", 0.5);
    set(f, "emit.rate", 1e7);
    assert_ok(flame_reset(f));
    assert_ok(flame_step(f, ((double)n - 0.5) * 1e-7));
    assert_int_equal(flame_particle_count(f), n);
    float pos[3 * 8];
    uint32_t count = 0;
    assert_ok(flame_get_particles(f, pos, NULL, 8, &count));
    for (uint32_t i = 0; i < 3 * count; ++i) assert_true(fabs(pos[i]) < 1e-6);
    return f;
}

static flame_camera front_camera(void) {
    flame_camera cam;
    const float eye[3] = {0, 0, 4}, target[3] = {0, 0, 0}, up[3] = {0, 1, 0};
    assert_ok(flame_camera_look_at(&cam, eye, target, up, 40.0f, 1.0f, 0.1f, 100.0f));
    return cam;
}

static uint8_t *render(flame_t *f, const flame_camera *cam) {
    uint8_t *img = malloc(W * H * 4);
    assert_non_null(img);
    memset(img, 0xAB, W * H * 4);
    assert_ok(flame_render_rgba(f, cam, img, W, H, W * 4));
    return img;
}

#define PX(img, x, y, c) ((img)[((y) * W + (x)) * 4 + (c)])

/* No particles: every pixel black, alpha 0; the padding of a wider stride
 * is left alone. */
static void test_empty_is_black(void **state) {
    (void)state;
    flame_t *f = NULL;
    assert_ok(flame_create(NULL, &f));
    flame_camera cam;
    assert_ok(flame_default_camera(f, 1.0f, &cam));
    const int stride = W * 4 + 16;
    uint8_t *img = malloc((size_t)stride * H);
    memset(img, 0xAB, (size_t)stride * H);
    assert_ok(flame_render_rgba(f, &cam, img, W, H, stride));
    for (int y = 0; y < H; ++y) {
        for (int x = 0; x < W * 4; ++x) assert_int_equal(img[y * stride + x], 0);
        for (int x = W * 4; x < stride; ++x) assert_int_equal(img[y * stride + x], 0xAB);
    }
    free(img);
    flame_destroy(f);
}

/* One particle: a symmetric splat, brightest at the particle, C_max there,
 * nothing beyond the radius; alpha is the largest channel. */
static void test_one_splat(void **state) {
    (void)state;
    flame_t *f = still_particles(1);
    const flame_camera cam = front_camera();
    uint8_t *img = render(f, &cam);
    /* The particle projects onto the image centre, the corner of 4 pixels.
       Radius in pixels: 0.5 / (4 tan 20deg) * 32. */
    const double r_px = 0.5 / (4.0 * tan(20.0 * M_PI / 180.0)) * (W / 2.0);
    int peak = 0, lit = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const int v = PX(img, x, y, 0);
            assert_int_equal(PX(img, x, y, 3), v); /* red is the largest channel */
            assert_true(abs(v - PX(img, W - 1 - x, y, 0)) <= 1);
            assert_true(abs(v - PX(img, x, H - 1 - y, 0)) <= 1);
            const double d = hypot(x + 0.5 - W / 2.0, y + 0.5 - H / 2.0);
            if (d > r_px + 0.5) assert_int_equal(v, 0);
            if (v > peak) peak = v;
            lit += v > 0;
        }
    /* Centre pixels at 0.7 px from the particle: C_max (1 - 0.7 / r_px). */
    const double expect = 0.4 * (1.0 - (sqrt(0.5) / r_px)) * 255.0;
    assert_true(abs(peak - (int)(expect + 0.5)) <= 3);
    assert_int_equal(PX(img, W / 2, H / 2, 0), peak);
    assert_true(lit > 300);
    free(img);
    flame_destroy(f);
}

/* Two identical particles at one point add: twice the light of one. */
static void test_two_add(void **state) {
    (void)state;
    flame_t *one = still_particles(1), *two = still_particles(2);
    const flame_camera cam = front_camera();
    uint8_t *a = render(one, &cam), *b = render(two, &cam);
    for (int i = 0; i < W * H * 4; ++i) assert_true(abs(2 * a[i] - b[i]) <= 1);
    free(a);
    free(b);
    flame_destroy(one);
    flame_destroy(two);
}

/* A particle behind the camera draws nothing and is not in the mesh. */
static void test_behind_camera(void **state) {
    (void)state;
    flame_t *f = still_particles(1);
    flame_camera cam;
    const float eye[3] = {0, 0, 4}, target[3] = {0, 0, 8}, up[3] = {0, 1, 0};
    assert_ok(flame_camera_look_at(&cam, eye, target, up, 40.0f, 1.0f, 0.1f, 100.0f));
    uint8_t *img = render(f, &cam);
    for (int i = 0; i < W * H * 4; ++i) assert_int_equal(img[i], 0);
    uint32_t n = 99;
    assert_ok(flame_build_mesh(f, &cam, NULL, 0, &n));
    assert_int_equal(n, 0);
    free(img);
    flame_destroy(f);
}

/* The mesh: K triangles a particle, the particle and its colour at the shared
 * vertex, black rim vertices at render.radius in the plane facing the camera. */
static void test_mesh(void **state) {
    (void)state;
    flame_t *f = still_particles(1);
    const flame_camera cam = front_camera();
    for (int K = 3; K <= 64; K += 61) {
        set(f, "render.triangles", K);
        uint32_t n = 0;
        assert_ok(flame_build_mesh(f, &cam, NULL, 0, &n));
        assert_int_equal(n, 3 * K);
        flame_vertex *v = malloc(n * sizeof *v);
        assert_ok(flame_build_mesh(f, &cam, v, n, &n));
        for (int t = 0; t < K; ++t) {
            const flame_vertex *tri = v + 3 * t;
            assert_true(hypot(tri[0].position[0], tri[0].position[1]) < 1e-6);
            assert_near(tri[0].color[0], 0.4, 1e-6);
            assert_near(tri[0].color[1], 0.3, 1e-6);
            for (int k = 1; k < 3; ++k) {
                const double dx = tri[k].position[0] - tri[0].position[0];
                const double dy = tri[k].position[1] - tri[0].position[1];
                assert_near(hypot(dx, dy), 0.5, 1e-6);
                /* faces the camera on +z: the rim has the particle's depth */
                assert_near(tri[k].position[2], tri[0].position[2], 1e-7);
                assert_true(tri[k].color[0] == 0 && tri[k].color[1] == 0 && tri[k].color[2] == 0);
            }
            /* Consecutive triangles share their rim vertex: a closed fan. */
            const flame_vertex *next = v + 3 * ((t + 1) % K);
            assert_memory_equal(tri[2].position, next[1].position, sizeof tri[2].position);
        }
        free(v);
    }
    flame_destroy(f);
}

/* The candle renders a flame: lit pixels, brighter than black, and the same
 * image twice for the same state. */
static void test_candle_renders(void **state) {
    (void)state;
    flame_t *f = NULL;
    assert_ok(flame_create(NULL, &f));
    for (int i = 0; i < 48; ++i) assert_ok(flame_step(f, 1.0 / 24));
    flame_camera cam;
    assert_ok(flame_default_camera(f, 1.0f, &cam));
    uint8_t *a = render(f, &cam), *b = render(f, &cam);
    assert_memory_equal(a, b, W * H * 4);
    int lit = 0, white = 0;
    for (int i = 0; i < W * H; ++i) {
        lit += a[4 * i] > 0;
        white += a[4 * i] == 255 && a[4 * i + 1] > 200;
    }
    assert_true(lit > 50);
    assert_true(white > 0); /* many particles saturate toward white (paper 4) */
    free(a);
    free(b);
    flame_destroy(f);
}

/* Both outputs write every pixel, the covered parts of the tiles and the
 * background around them alike: a candle on an image of several tiles, not
 * multiples of the tile size, into buffers full of garbage (NaN floats, 0xAB
 * bytes). The float image is finite and non-negative everywhere, and the
 * 8-bit image is exactly its conversion (each channel clamped to [0, 1],
 * times 255, plus 0.5, truncated; alpha the largest). */
static void test_outputs_cover_the_image(void **state) {
    (void)state;
    enum { BW = 301, BH = 203 };
    flame_t *f = NULL;
    assert_ok(flame_create(NULL, &f));
    for (int i = 0; i < 48; ++i) assert_ok(flame_step(f, 1.0 / 24));
    flame_camera cam;
    assert_ok(flame_default_camera(f, (float)BW / BH, &cam));
    float *fl = malloc(sizeof(float) * 4 * BW * BH);
    uint8_t *img = malloc(4 * BW * BH);
    assert_non_null(fl);
    assert_non_null(img);
    memset(fl, 0xFF, sizeof(float) * 4 * BW * BH); /* NaN */
    memset(img, 0xAB, 4 * BW * BH);
    assert_ok(flame_render_float(f, &cam, fl, BW, BH, BW * 16));
    assert_ok(flame_render_rgba(f, &cam, img, BW, BH, BW * 4));
    int lit = 0, dark = 0;
    for (int i = 0; i < BW * BH; ++i) {
        int byte[3], top = 0;
        for (int c = 0; c < 3; ++c) {
            const float v = fl[4 * i + c];
            assert_true(isfinite(v) && v >= 0.0f);
            const float k = v < 1.0f ? v : 1.0f;
            byte[c] = (int)(k * 255.0f + 0.5f);
            if (byte[c] > top) top = byte[c];
            assert_int_equal(img[4 * i + c], byte[c]);
        }
        assert_int_equal(img[4 * i + 3], top);
        assert_true(fl[4 * i + 3] == fmaxf(fl[4 * i], fmaxf(fl[4 * i + 1], fl[4 * i + 2])));
        lit += top > 0;
        dark += fl[4 * i] == 0.0f && fl[4 * i + 1] == 0.0f && fl[4 * i + 2] == 0.0f;
    }
    assert_true(lit > 100);
    assert_true(dark > BW * BH / 2); /* most of the view is background */
    free(fl);
    free(img);
    flame_destroy(f);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_empty_is_black),
        cmocka_unit_test(test_one_splat),
        cmocka_unit_test(test_two_add),
        cmocka_unit_test(test_behind_camera),
        cmocka_unit_test(test_mesh),
        cmocka_unit_test(test_candle_renders),
        cmocka_unit_test(test_outputs_cover_the_image),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
