/*
 * The oracle: flame_render_rgba() must give the image OSMesa (llvmpipe, an
 * independent rasteriser) draws from flame_build_mesh()'s triangles, added up
 * in a GL_FLOAT buffer with no clamping and no depth test, converted to 8 bits
 * the way the library documents. Allowed: 1 of 255 on any channel (the two
 * add the same fragments in a different order, in float).
 *
 * FLAME_ORACLE_DUMP=DIR writes DIR/<case>_{cpu,gl}.ppm for a failing case.
 */
#define _POSIX_C_SOURCE 200809L
#define GL_GLEXT_PROTOTYPES 1

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <flame3d.h>

#include <GL/osmesa.h>
#include <GL/gl.h>
#include <GL/glext.h>

#include "gl_additive.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static OSMesaContext g_ctx;

/* ---- the GL side: demo/gl_additive.h, as the demo draws ------------------- */

/* Make a float RGBA buffer of w x h current and set up additive drawing. */
static void gl_setup(float *buffer, int32_t w, int32_t h)
{
    assert_true(OSMesaMakeCurrent(g_ctx, buffer, GL_FLOAT, w, h));
    assert_int_equal(flame_gl_additive_state(w, h), 0);
}

/* OSMesa's render of f's mesh for cam, as 8-bit RGBA, top row first. */
static void gl_render(flame_t *f, const flame_camera *cam, int32_t w, int32_t h, uint8_t *out)
{
    float *buffer = malloc((size_t)w * (size_t)h * 4 * sizeof(float));
    flame_vertex *mesh;
    uint32_t count = 0, count2 = 0;
    int32_t x, y;

    assert_non_null(buffer);
    assert_int_equal(flame_build_mesh(f, cam, NULL, 0, &count), FLAME_OK);
    assert_int_equal(count % 3, 0);
    mesh = malloc(((size_t)count + 1) * sizeof *mesh);
    assert_non_null(mesh);
    assert_int_equal(flame_build_mesh(f, cam, mesh, count, &count2), FLAME_OK);
    assert_int_equal(count2, count);

    gl_setup(buffer, w, h);
    {
        /* render.accumulate = 0: each triangle replaces, i.e. no blending. */
        double accumulate = 1.0;
        assert_int_equal(flame_get_param(f, FLAME_PARAM_RENDER_ACCUMULATE, &accumulate), FLAME_OK);
        if (accumulate == 0.0)
            glDisable(GL_BLEND);
    }
    glClear(GL_COLOR_BUFFER_BIT);
    glMatrixMode(GL_PROJECTION);
    glLoadMatrixf(cam->proj);
    glMatrixMode(GL_MODELVIEW);
    glLoadMatrixf(cam->view);
    glVertexPointer(3, GL_FLOAT, (GLsizei)sizeof(flame_vertex), mesh[0].position);
    glColorPointer(3, GL_FLOAT, (GLsizei)sizeof(flame_vertex), mesh[0].color);
    glDrawArrays(GL_TRIANGLES, 0, (GLsizei)count);
    glFinish();
    assert_int_equal(glGetError(), GL_NO_ERROR);

    for (y = 0; y < h; y++) { /* OSMesa's row 0 is the bottom */
        const float *src = buffer + (size_t)(h - 1 - y) * (size_t)w * 4;
        uint8_t *dst = out + (size_t)y * (size_t)w * 4;
        for (x = 0; x < w; x++) {
            uint8_t r = flame_gl_to_byte(src[4 * x]), g = flame_gl_to_byte(src[4 * x + 1]),
                    b = flame_gl_to_byte(src[4 * x + 2]), a = r > g ? r : g;
            dst[4 * x] = r;
            dst[4 * x + 1] = g;
            dst[4 * x + 2] = b;
            dst[4 * x + 3] = a > b ? a : b;
        }
    }
    free(mesh);
    free(buffer);
}

/* ---- comparing ------------------------------------------------------------ */

static void dump_ppm(const char *name, const char *which, const uint8_t *rgba, int32_t w,
                     int32_t h)
{
    const char *dir = getenv("FLAME_ORACLE_DUMP");
    char path[1024];
    FILE *fp;
    size_t i;
    if (dir == NULL || *dir == '\0')
        return;
    snprintf(path, sizeof path, "%s/%s_%s.ppm", dir, name, which);
    fp = fopen(path, "wb");
    if (fp == NULL)
        return;
    fprintf(fp, "P6\n%d %d\n255\n", w, h);
    for (i = 0; i < (size_t)w * (size_t)h; i++)
        fwrite(rgba + 4 * i, 1, 3, fp);
    fclose(fp);
}

/* Count lit pixels (any channel > 0). */
static size_t lit_pixels(const uint8_t *rgba, int32_t w, int32_t h, int *peak)
{
    size_t i, n = 0;
    *peak = 0;
    for (i = 0; i < (size_t)w * (size_t)h; i++) {
        int m = rgba[4 * i + 3];
        if (rgba[4 * i] | rgba[4 * i + 1] | rgba[4 * i + 2])
            n++;
        if (m > *peak)
            *peak = m;
    }
    return n;
}

/* Render f both ways and compare; min_lit: least lit pixels either must have. */
/* max_bad: pixels allowed off by more than 1. 0 when the triangles add up:
   where the two rasterisers' 1/256-pixel snapping decides a pixel centre on
   an edge differently, the pixel's value is the edge's, next to 0. Without
   accumulation a pixel shows the last triangle over it, so such a centre
   shows one fan or the one drawn before it: a handful of pixels may differ. */
static void compare_within(const char *name, flame_t *f, const flame_camera *cam, int32_t w,
                           int32_t h, size_t min_lit, size_t max_bad)
{
    size_t n = (size_t)w * (size_t)h * 4, i, bad = 0, lit_cpu, lit_gl;
    uint8_t *cpu = malloc(n), *gl = malloc(n);
    int max_diff = 0, peak_cpu, peak_gl;
    size_t where = 0;

    assert_non_null(cpu);
    assert_non_null(gl);
    memset(cpu, 0xAB, n); /* every byte must be overwritten */
    assert_int_equal(flame_render_rgba(f, cam, cpu, w, h, 4 * w), FLAME_OK);
    gl_render(f, cam, w, h, gl);

    for (i = 0; i < n; i += 4) {
        int c, worst = 0;
        for (c = 0; c < 4; c++) {
            int d = abs((int)cpu[i + (size_t)c] - (int)gl[i + (size_t)c]);
            if (d > worst)
                worst = d;
        }
        if (worst > 1)
            bad++;
        if (worst > max_diff) {
            max_diff = worst;
            where = i / 4;
        }
    }
    lit_cpu = lit_pixels(cpu, w, h, &peak_cpu);
    lit_gl = lit_pixels(gl, w, h, &peak_gl);
    print_message("%s: %dx%d, %u particles, lit pixels cpu %zu gl %zu, peak cpu %d gl %d, "
                  "max diff %d at (%zu, %zu), %zu pixels off by > 1\n",
                  name, w, h, (unsigned)flame_particle_count(f), lit_cpu, lit_gl, peak_cpu,
                  peak_gl, max_diff, where % (size_t)w, where / (size_t)w, bad);
    if (getenv("FLAME_ORACLE_DUMP_ALL") != NULL) {
        dump_ppm(name, "cpu", cpu, w, h);
        dump_ppm(name, "gl", gl, w, h);
    }
    if (bad > 0) {
        const uint8_t *a = cpu + 4 * where, *b = gl + 4 * where;
        print_error("%s: worst pixel (%zu, %zu): cpu %d,%d,%d,%d gl %d,%d,%d,%d\n", name,
                    where % (size_t)w, where / (size_t)w, a[0], a[1], a[2], a[3], b[0], b[1],
                    b[2], b[3]);
        dump_ppm(name, "cpu", cpu, w, h);
        dump_ppm(name, "gl", gl, w, h);
    }
    /* Two black images would agree and prove nothing. */
    assert_true(lit_cpu >= min_lit);
    assert_true(lit_gl >= min_lit);
    assert_true(peak_cpu > 0);
    if (bad > max_bad)
        fail_msg("%s: %zu pixels off by more than 1, at most %zu allowed", name, bad, max_bad);
    free(cpu);
    free(gl);
}

static void compare(const char *name, flame_t *f, const flame_camera *cam, int32_t w, int32_t h,
                    size_t min_lit)
{
    compare_within(name, f, cam, w, h, min_lit, 0);
}

/* ---- cases ------------------------------------------------------------------ */

static flame_t *make_flame(const char *preset, int steps, double dt)
{
    flame_config cfg;
    flame_t *f = NULL;
    int i;
    flame_config_init(&cfg);
    cfg.preset = preset;
    cfg.seed = 7;
    assert_int_equal(flame_create(&cfg, &f), FLAME_OK);
    assert_non_null(f);
    for (i = 0; i < steps; i++)
        assert_int_equal(flame_step(f, dt), FLAME_OK);
    if (steps > 0)
        assert_true(flame_particle_count(f) > 0);
    return f;
}

static void default_case(const char *name, const char *preset, int32_t w, int32_t h)
{
    flame_t *f = make_flame(preset, 60, 1.0 / 24);
    flame_camera cam;
    assert_int_equal(flame_default_camera(f, (float)w / (float)h, &cam), FLAME_OK);
    compare(name, f, &cam, w, h, 100);
    flame_destroy(f);
}

static void test_candle_256(void **state)
{
    (void)state;
    default_case("candle_256", "candle", 256, 256);
}

static void test_candle_512x384(void **state)
{
    (void)state;
    default_case("candle_512x384", "candle", 512, 384);
}

static void test_bonfire_256(void **state)
{
    (void)state;
    default_case("bonfire_256", "bonfire", 256, 256);
}

/* The centre of the live particles. */
/* Without accumulation (paper Fig. 16): the last triangle over a pixel wins,
 * in submission order, in both renderers. */
static void test_candle_no_accumulation(void **state)
{
    flame_t *f = make_flame("candle", 60, 1.0 / 24);
    flame_camera cam;
    (void)state;
    assert_int_equal(flame_set_param(f, FLAME_PARAM_RENDER_ACCUMULATE, 0.0), FLAME_OK);
    assert_int_equal(flame_default_camera(f, 1.0f, &cam), FLAME_OK);
    /* At most 1 pixel in 4096 decided the other way at an edge (measured: 2 of 65536). */
    compare_within("candle_no_accumulation", f, &cam, 256, 256, 100, 16);
    flame_destroy(f);
}

static void particle_centre(const flame_t *f, float c[3])
{
    uint32_t n = flame_particle_count(f), count = 0, i;
    float *xyz = malloc((size_t)n * 3 * sizeof(float));
    double s[3] = {0, 0, 0};
    assert_non_null(xyz);
    assert_int_equal(flame_get_particles(f, xyz, NULL, n, &count), FLAME_OK);
    assert_int_equal(count, n);
    for (i = 0; i < n; i++) {
        s[0] += xyz[3 * i];
        s[1] += xyz[3 * i + 1];
        s[2] += xyz[3 * i + 2];
    }
    for (i = 0; i < 3; i++)
        c[i] = (float)(s[i] / n);
    free(xyz);
}

/* A camera on the line from the default camera's eye to the particles' centre,
   at fraction `closer` of the default distance, looking at the centre. */
static void closer_camera(const flame_t *f, float aspect, float closer, float z_near,
                          flame_camera *cam)
{
    flame_camera def;
    float eye[3], target[3], up[3], e[3];
    const float *v = def.view;
    int i;
    assert_int_equal(flame_default_camera(f, aspect, &def), FLAME_OK);
    for (i = 0; i < 3; i++) /* eye = -R^T t, R the view's rotation, t its translation */
        e[i] = -(v[4 * i] * v[12] + v[4 * i + 1] * v[13] + v[4 * i + 2] * v[14]);
    up[0] = v[1]; /* the camera's up, in world space: the rotation's second row */
    up[1] = v[5];
    up[2] = v[9];
    particle_centre(f, target);
    for (i = 0; i < 3; i++)
        eye[i] = target[i] + closer * (e[i] - target[i]);
    assert_int_equal(flame_camera_look_at(cam, eye, target, up, 45.0f, aspect, z_near, 100.0f),
                     FLAME_OK);
}

/* Big splats: the camera at a quarter of the default distance. */
static void test_candle_close(void **state)
{
    flame_t *f = make_flame("candle", 60, 1.0 / 24);
    flame_camera cam;
    (void)state;
    closer_camera(f, 1.0f, 0.25f, 0.01f, &cam);
    compare("candle_close", f, &cam, 256, 256, 1000);
    flame_destroy(f);
}

/* Live particles at or behind the plane z_eye = -z_near (the fans face the
   camera, so each lies wholly on one side; these must not be drawn). */
static uint32_t particles_behind_near_plane(const flame_t *f, const flame_camera *cam,
                                            float z_near)
{
    uint32_t n = flame_particle_count(f), count = 0, i, behind = 0;
    float *xyz = malloc(((size_t)n + 1) * 3 * sizeof(float));
    const float *v = cam->view;
    assert_non_null(xyz);
    assert_int_equal(flame_get_particles(f, xyz, NULL, n, &count), FLAME_OK);
    for (i = 0; i < count; i++) {
        const float *p = xyz + 3 * i;
        float z = v[2] * p[0] + v[6] * p[1] + v[10] * p[2] + v[14];
        behind += !(z < -z_near);
    }
    free(xyz);
    return behind;
}

/* The camera inside the flame: the near plane cuts splats, some lie behind. */
static void test_bonfire_near_plane(void **state)
{
    flame_t *f = make_flame("bonfire", 60, 1.0 / 24);
    flame_camera cam;
    uint32_t behind;
    (void)state;
    closer_camera(f, 4.0f / 3.0f, 0.02f, 0.05f, &cam);
    behind = particles_behind_near_plane(f, &cam, 0.05f);
    print_message("bonfire_near_plane: %u of %u particles behind the near plane\n",
                  (unsigned)behind, (unsigned)flame_particle_count(f));
    assert_true(behind > 0);
    compare("bonfire_near_plane", f, &cam, 320, 240, 100);
    flame_destroy(f);
}

/* One particle: one fan, its rim and centre exactly as GL draws them. */
static void test_single_particle(void **state)
{
    flame_t *f = make_flame("candle", 0, 0.0);
    flame_camera cam;
    int i;
    (void)state;
    for (i = 0; i < 100 && flame_particle_count(f) == 0; i++)
        assert_int_equal(flame_step(f, 1.0 / 200), FLAME_OK);
    assert_true(flame_particle_count(f) >= 1);
    assert_true(flame_particle_count(f) <= 2);
    assert_int_equal(flame_default_camera(f, 1.0f, &cam), FLAME_OK);
    compare("single_particle", f, &cam, 256, 256, 4);
    flame_destroy(f);
}

/* 10,000 particles of radius about 8 px at 512x512 (the benchmark's scene):
   the candle's emitter and vortices without the interaction, long-lived,
   colours scaled down so that the sums stay below saturation. */
static void test_ten_thousand(void **state)
{
    flame_config cfg;
    flame_t *f = NULL;
    flame_camera cam;
    int32_t id;
    int i;
    (void)state;
    flame_config_init(&cfg);
    cfg.preset = "candle";
    cfg.seed = 11;
    cfg.max_particles = 10000;
    assert_int_equal(flame_create(&cfg, &f), FLAME_OK);
    assert_int_equal(flame_set_effects(f, FLAME_EFFECT_ALL & ~(uint32_t)FLAME_EFFECT_INTERACTION),
                     FLAME_OK);
    assert_int_equal(flame_param_find("particle.lifetime", &id), FLAME_OK);
    assert_int_equal(flame_set_param(f, id, 4.0), FLAME_OK);
    assert_int_equal(flame_param_find("emit.rate", &id), FLAME_OK);
    assert_int_equal(flame_set_param(f, id, 15000.0), FLAME_OK);
    assert_int_equal(flame_set_param(f, FLAME_PARAM_COLOR_R, 0.06), FLAME_OK);
    assert_int_equal(flame_set_param(f, FLAME_PARAM_COLOR_G, 0.026), FLAME_OK);
    assert_int_equal(flame_set_param(f, FLAME_PARAM_COLOR_B, 0.008), FLAME_OK);
    for (i = 0; i < 200 && flame_particle_count(f) < 10000; i++)
        assert_int_equal(flame_step(f, 1.0 / 24), FLAME_OK);
    assert_int_equal(flame_particle_count(f), 10000);
    assert_int_equal(flame_default_camera(f, 1.0f, &cam), FLAME_OK);
    /* 8 px at the default camera's distance: a unit at depth d spans
       proj[5] * 256 / d pixels. */
    assert_int_equal(flame_set_param(f, FLAME_PARAM_RENDER_RADIUS,
                                     8.0 * -cam.view[14] / (cam.proj[5] * 256.0)),
                     FLAME_OK);
    compare("ten_thousand", f, &cam, 512, 512, 10000);
    /* The same on 2 threads. */
    assert_int_equal(flame_set_threads(f, 2), FLAME_OK);
    compare("ten_thousand_2_threads", f, &cam, 512, 512, 10000);
    flame_destroy(f);
}

static int setup(void **state)
{
    static const int attribs[] = {OSMESA_FORMAT,  OSMESA_RGBA, OSMESA_DEPTH_BITS,     0,
                                  OSMESA_PROFILE, OSMESA_COMPAT_PROFILE, 0};
    (void)state;
    g_ctx = OSMesaCreateContextAttribs(attribs, NULL);
    return g_ctx == NULL ? -1 : 0;
}

static int teardown(void **state)
{
    (void)state;
    OSMesaDestroyContext(g_ctx);
    return 0;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_single_particle), cmocka_unit_test(test_candle_256),
        cmocka_unit_test(test_candle_512x384),  cmocka_unit_test(test_bonfire_256),
        cmocka_unit_test(test_candle_close),    cmocka_unit_test(test_bonfire_near_plane),
        cmocka_unit_test(test_candle_no_accumulation), cmocka_unit_test(test_ten_thousand),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
