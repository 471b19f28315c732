/*
 * The CPU renderer against Mesa llvmpipe through OSMesa (issue 7): the same
 * flame, the same mesh, 512x512, both timed in this run. For 1,000, 10,000
 * and 100,000 particles (the candle's emitter and vortices without the
 * interaction, stepped until that many live, splats of radius about 8 px at
 * the flame's depth, colours scaled by 1000 / N so the image does not
 * saturate): median milliseconds a frame of llvmpipe on 2 threads
 * (LP_NUM_THREADS=2) and of flame_render_rgba on 1 and 2 threads, their
 * ratio, and the largest 8-bit difference. Then the candle's step + render
 * per frame on one thread, the two apart, and the same with splats of 8 px
 * (the candle's are 43 px), and the candle's frame again on each CPU in
 * turn (this machine's two virtual CPUs have run at speeds 12% to 30% apart;
 * unpinned, a run takes whichever the scheduler gives it). A table, then CSV
 * lines ("csv,...").
 *
 * llvmpipe is timed two ways: "gl draw" is glClear + glDrawArrays + glFinish
 * alone (what the ratio uses: the harder comparison), "gl frame" adds what the
 * demo does around it (flame_build_mesh twice, the 8-bit conversion).
 */
#define _GNU_SOURCE /* sched_setaffinity */
#define GL_GLEXT_PROTOTYPES 1

#include <flame3d.h>

#include <GL/osmesa.h>
#include <GL/gl.h>
#include <GL/glext.h>

#include "gl_additive.h"

#include <math.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

enum { W = 512, H = 512, REPS = 9 };

static double now_ms(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e3 + (double)t.tv_nsec * 1e-6;
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static void check(flame_result r, const char *what)
{
    if (r != FLAME_OK) {
        fprintf(stderr, "bench_render: %s: %s\n", what, flame_last_error(NULL));
        exit(1);
    }
}

static void set(flame_t *f, const char *name, double v)
{
    int32_t id;
    check(flame_param_find(name, &id), name);
    check(flame_set_param(f, id, v), name);
}

/* ---- the OSMesa side, as demo/flame_demo.c draws ---------------------------- */

static OSMesaContext g_ctx;
static float *g_buffer;

static void gl_open(void)
{
    static const int attribs[] = {OSMESA_FORMAT,       OSMESA_RGBA, OSMESA_DEPTH_BITS,  0,
                                  OSMESA_STENCIL_BITS, 0,           OSMESA_ACCUM_BITS,  0,
                                  OSMESA_PROFILE,      OSMESA_COMPAT_PROFILE, 0};
    g_ctx = OSMesaCreateContextAttribs(attribs, NULL);
    g_buffer = malloc((size_t)W * H * 4 * sizeof(float));
    if (g_ctx == NULL || g_buffer == NULL || !OSMesaMakeCurrent(g_ctx, g_buffer, GL_FLOAT, W, H)) {
        fprintf(stderr, "bench_render: OSMesa setup failed\n");
        exit(1);
    }
    if (flame_gl_additive_state(W, H) != 0) {
        fprintf(stderr, "bench_render: OpenGL setup failed\n");
        exit(1);
    }
}

/* One llvmpipe frame of f's mesh into rgba (8 bits, top row first); *draw_ms
   gets the draw alone. Returns the whole frame's milliseconds. */
static double gl_frame(flame_t *f, const flame_camera *cam, flame_vertex **mesh,
                       uint32_t *mesh_cap, uint8_t *rgba, double *draw_ms)
{
    const double t0 = now_ms();
    uint32_t count = 0;
    double t1, t2;
    int x, y;
    check(flame_build_mesh(f, cam, NULL, 0, &count), "flame_build_mesh");
    if (count > *mesh_cap) {
        free(*mesh);
        *mesh = malloc((size_t)count * sizeof **mesh);
        if (*mesh == NULL) exit(1);
        *mesh_cap = count;
    }
    check(flame_build_mesh(f, cam, *mesh, *mesh_cap, &count), "flame_build_mesh");
    t1 = now_ms();
    glClear(GL_COLOR_BUFFER_BIT);
    glMatrixMode(GL_PROJECTION);
    glLoadMatrixf(cam->proj);
    glMatrixMode(GL_MODELVIEW);
    glLoadMatrixf(cam->view);
    glVertexPointer(3, GL_FLOAT, (GLsizei)sizeof(flame_vertex), (*mesh)[0].position);
    glColorPointer(3, GL_FLOAT, (GLsizei)sizeof(flame_vertex), (*mesh)[0].color);
    glDrawArrays(GL_TRIANGLES, 0, (GLsizei)count);
    glFinish();
    t2 = now_ms();
    for (y = 0; y < H; y++) {
        const float *src = g_buffer + (size_t)(H - 1 - y) * W * 4;
        uint8_t *dst = rgba + (size_t)y * W * 4;
        for (x = 0; x < W; x++) {
            uint8_t r = flame_gl_to_byte(src[4 * x]), g = flame_gl_to_byte(src[4 * x + 1]), b = flame_gl_to_byte(src[4 * x + 2]);
            uint8_t a = r > g ? r : g;
            dst[4 * x] = r;
            dst[4 * x + 1] = g;
            dst[4 * x + 2] = b;
            dst[4 * x + 3] = a > b ? a : b;
        }
    }
    *draw_ms = t2 - t1;
    return now_ms() - t0;
}

/* ---- the scene ---------------------------------------------------------------- */

/* The candle's emitter and vortices, no interaction, n particles alive. */
static flame_t *make_flame(uint32_t n)
{
    flame_config cfg;
    flame_t *f = NULL;
    int i;
    const double scale = n > 1000 ? 1000.0 / n : 1.0;
    flame_config_init(&cfg);
    cfg.preset = "candle";
    cfg.seed = 11;
    cfg.max_particles = n;
    check(flame_create(&cfg, &f), "flame_create");
    check(flame_set_effects(f, FLAME_EFFECT_ALL & ~(uint32_t)FLAME_EFFECT_INTERACTION), "effects");
    set(f, "particle.lifetime", 4.0);
    set(f, "emit.rate", 1.5 * n);
    set(f, "color.r", 0.6 * scale);
    set(f, "color.g", 0.26 * scale);
    set(f, "color.b", 0.08 * scale);
    for (i = 0; i < 200 && flame_particle_count(f) < n; i++) check(flame_step(f, 1.0 / 24), "flame_step");
    return f;
}

/* A radius of about px pixels at the particles' mean depth for cam. */
static double radius_for(const flame_t *f, const flame_camera *cam, double px)
{
    uint32_t n = flame_particle_count(f), count = 0, i;
    float *xyz = malloc(((size_t)n + 1) * 3 * sizeof(float));
    double depth = 0.0;
    const float *v = cam->view;
    check(flame_get_particles(f, xyz, NULL, n, &count), "flame_get_particles");
    for (i = 0; i < count; i++) {
        const float *p = xyz + 3 * i;
        depth -= v[2] * p[0] + v[6] * p[1] + v[10] * p[2] + v[14];
    }
    free(xyz);
    depth /= count ? count : 1;
    /* proj[5] = 1 / tan(fov_y / 2): a unit at depth d spans proj[5] * H / 2 / d pixels. */
    return px * depth / (cam->proj[5] * 0.5 * H);
}

static double ours(flame_t *f, const flame_camera *cam, uint32_t threads, uint8_t *rgba)
{
    double t[REPS];
    int i;
    check(flame_set_threads(f, threads), "flame_set_threads");
    check(flame_render_rgba(f, cam, rgba, W, H, 4 * W), "flame_render_rgba"); /* warm-up */
    for (i = 0; i < REPS; i++) {
        const double t0 = now_ms();
        check(flame_render_rgba(f, cam, rgba, W, H, 4 * W), "flame_render_rgba");
        t[i] = now_ms() - t0;
    }
    return median(t, REPS);
}

/* The candle's camera sees 2.2 tan(15 deg) units above the centre over 256
   px: radius 0.1 is 43.4 px, and this radius 8 px. */
static const double small_radius = 8.0 / 256.0 * 2.2 * 0.26794919243112270;
enum { candle_frames = 1000 };

/* Median microseconds of a candle frame on one thread after a warm-up:
   what = 1 step, 2 render, 3 both; radius > 0 sets render.radius. */
static double candle_frame(uint8_t *rgba, double radius, int what)
{
    flame_config cfg;
    flame_t *f = NULL;
    flame_camera cam;
    static double t[candle_frames];
    int i;
    flame_config_init(&cfg);
    cfg.preset = "candle";
    cfg.seed = 3;
    check(flame_create(&cfg, &f), "flame_create");
    if (radius > 0)
        check(flame_set_param(f, FLAME_PARAM_RENDER_RADIUS, radius), "render.radius");
    check(flame_default_camera(f, 1.0f, &cam), "flame_default_camera");
    for (i = 0; i < 100; i++) { /* warm-up: the flame grows to its size */
        check(flame_step(f, 1.0 / 24), "flame_step");
        check(flame_render_rgba(f, &cam, rgba, W, H, 4 * W), "flame_render_rgba");
    }
    for (i = 0; i < candle_frames; i++) {
        double t0;
        if (what == 2) /* the flame moves on, untimed */
            check(flame_step(f, 1.0 / 24), "flame_step");
        t0 = now_ms();
        if (what & 1)
            check(flame_step(f, 1.0 / 24), "flame_step");
        if (what & 2)
            check(flame_render_rgba(f, &cam, rgba, W, H, 4 * W), "flame_render_rgba");
        t[i] = now_ms() - t0;
    }
    flame_destroy(f);
    return 1e3 * median(t, candle_frames);
}

int main(void)
{
    static const uint32_t sizes[3] = {1000, 10000, 100000};
    double gl_draw[3], gl_whole[3], one[3], two[3];
    int diff[3], s;
    uint32_t alive[3];
    uint8_t *cpu = malloc((size_t)W * H * 4), *gl = malloc((size_t)W * H * 4);
    flame_vertex *mesh = NULL;
    uint32_t mesh_cap = 0;
    double candle_us;

    /* llvmpipe reads it when the first context is made. */
    setenv("LP_NUM_THREADS", "2", 1);
    gl_open();
    for (s = 0; s < 3; s++) {
        flame_t *f = make_flame(sizes[s]);
        flame_camera cam;
        double d[REPS], w[REPS];
        size_t i;
        int r;
        check(flame_default_camera(f, 1.0f, &cam), "flame_default_camera");
        set(f, "render.radius", radius_for(f, &cam, 8.0));
        alive[s] = flame_particle_count(f);
        gl_frame(f, &cam, &mesh, &mesh_cap, gl, &d[0]); /* warm-up */
        for (r = 0; r < REPS; r++) w[r] = gl_frame(f, &cam, &mesh, &mesh_cap, gl, &d[r]);
        gl_draw[s] = median(d, REPS);
        gl_whole[s] = median(w, REPS);
        one[s] = ours(f, &cam, 1, cpu);
        two[s] = ours(f, &cam, 2, cpu);
        diff[s] = 0;
        for (i = 0; i < (size_t)W * H * 4; i++) {
            const int dd = abs((int)cpu[i] - (int)gl[i]);
            if (dd > diff[s]) diff[s] = dd;
        }
        flame_destroy(f);
    }

    /* The candle on one thread: step + render a frame, median of 1000; then
       the step and the render apart, and the same with the splats 8 px in
       radius (the size of the llvmpipe comparison) instead of the candle's
       43 px. */
    candle_us = candle_frame(cpu, 0.0, 3);
    {
        const double step_us = candle_frame(cpu, 0.0, 1), render_us = candle_frame(cpu, 0.0, 2);
        const double small_us = candle_frame(cpu, small_radius, 3);
        const double small_render_us = candle_frame(cpu, small_radius, 2);
        printf("candle, 1 thread, median of %d frames: step + 512x512 render %.1f us (step alone "
               "%.1f, render alone %.1f); with splats of 8 px (render.radius %.4g): %.1f us "
               "(render alone %.1f)\n",
               candle_frames, candle_us, step_us, render_us, small_radius, small_us, small_render_us);
        printf("csv,candle_step_us,%.2f\ncsv,candle_render_us,%.2f\ncsv,candle_8px_step_render_us,%.2f\n"
               "csv,candle_8px_render_us,%.2f\n", step_us, render_us, small_us, small_render_us);
    }
#ifdef __linux__
    {
        /* The candle's frame pinned to each CPU the process may use, twice
           in turn (0, 1, 0, 1: the host's speed drifts), then unpinned again. */
        cpu_set_t all, one_cpu;
        int c, pass;
        if (sched_getaffinity(0, sizeof all, &all) == 0) {
            for (pass = 0; pass < 2; pass++)
                for (c = 0; c < CPU_SETSIZE && c < 64; c++) {
                    double us;
                    if (!CPU_ISSET(c, &all)) continue;
                    CPU_ZERO(&one_cpu);
                    CPU_SET(c, &one_cpu);
                    if (sched_setaffinity(0, sizeof one_cpu, &one_cpu) != 0) continue;
                    us = candle_frame(cpu, 0.0, 3);
                    printf("candle on CPU %d (pass %d): step + render %.1f us\ncsv,candle_cpu%d_pass%d_us,%.2f\n", c,
                           pass + 1, us, c, pass + 1, us);
                }
            sched_setaffinity(0, sizeof all, &all);
        }
    }
#endif

    printf("\n%9s %8s %12s %13s %10s %10s %10s %10s\n", "particles", "alive", "gl draw ms",
           "gl frame ms", "ours 1t ms", "ours 2t ms", "ratio 2t", "max diff");
    for (s = 0; s < 3; s++)
        printf("%9u %8u %12.2f %13.2f %10.3f %10.3f %9.1fx %10d\n", (unsigned)sizes[s],
               (unsigned)alive[s], gl_draw[s], gl_whole[s], one[s], two[s], gl_draw[s] / two[s],
               diff[s]);
    printf("\ncsv,particles,alive,gl_draw_ms,gl_frame_ms,ours_1t_ms,ours_2t_ms,ratio_2t,max_diff_255\n");
    for (s = 0; s < 3; s++)
        printf("csv,%u,%u,%.3f,%.3f,%.4f,%.4f,%.2f,%d\n", (unsigned)sizes[s], (unsigned)alive[s],
               gl_draw[s], gl_whole[s], one[s], two[s], gl_draw[s] / two[s], diff[s]);
    printf("csv,candle_step_render_1t_us,%.2f\n", candle_us);

    OSMesaDestroyContext(g_ctx);
    free(g_buffer);
    free(mesh);
    free(cpu);
    free(gl);
    return 0;
}
