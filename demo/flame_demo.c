/*
 * flame_demo: simulate a flame3d preset and write PNG frames plus a contact
 * sheet. Renders either with OSMesa (the library's exported triangles drawn
 * additively into a float buffer, as an engine would with its own GPU) or with
 * the library's CPU renderer, flame_render_rgba().
 *
 *   flame_demo [--preset candle | --scene FILE] [--renderer gl|cpu] [--frames 240]
 *              [--size 512x512] [--fps 24] [--seed 1] [--threads 1] [--out out]
 *
 * Exit status: 0 done, 1 a library, OSMesa or file error, 2 a bad option.
 */
#define _POSIX_C_SOURCE 200809L
#define GL_GLEXT_PROTOTYPES 1

#include "png_write.h"

#include <flame3d.h>

#include <GL/osmesa.h>
#include <GL/gl.h>
#include <GL/glext.h>

#include "gl_additive.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <time.h>

#define SHEET_EVERY 30    /* one tile per 30 frames: 0, 30, 60, ... */
#define SHEET_COLUMNS 4
#define SHEET_GAP 2       /* pixels of dark grey between tiles */
#define MAX_FRAMES 1000000
#define MAX_SIDE 65536
#define MAX_PIXELS (1u << 28) /* flame_render_rgba's limit, also the sheet's */

typedef enum renderer_kind { RENDERER_GL, RENDERER_CPU } renderer_kind;

typedef struct options {
    const char *preset;
    const char *scene;      /* a scene file (TOML), or NULL */
    renderer_kind renderer;
    int32_t frames;
    int32_t width, height;
    double fps;
    uint64_t seed;
    int32_t threads;
    const char *out;
} options;

/* ---- options ------------------------------------------------------------ */

static void usage(FILE *to)
{
    int32_t i, n = flame_preset_count();
    fprintf(to,
            "usage: flame_demo [options]\n"
            "Simulate a flame preset and write PNG frames DIR/frame_0000.png, ... and\n"
            "DIR/sheet.png, every %dth frame at half size, %d columns, on black.\n"
            "\n"
            "  --scene FILE     a scene file (TOML, docs/scenes.md) instead of a preset\n"
            "  --preset NAME    preset to simulate (default candle):",
            SHEET_EVERY, SHEET_COLUMNS);
    for (i = 0; i < n; i++)
        fprintf(to, " %s", flame_preset_name(i));
    fprintf(to,
            "\n"
            "  --renderer R     gl: OSMesa draws the library's triangles into a float\n"
            "                   buffer; cpu: the library's flame_render_rgba (default gl)\n"
            "  --frames N       frames to render, 1..%d (default 240)\n"
            "  --size WxH       image size in pixels, each side 1..%d (default 512x512)\n"
            "  --fps F          steps per second: each frame advances 1/F s (default 24)\n"
            "  --seed S         random seed, 0..18446744073709551615 (default 1)\n"
            "  --threads N      threads of the step and the CPU renderer, 1..64 (default 1;\n"
            "                   the frames are the same for any N)\n"
            "  --out DIR        output directory, created if missing (default out)\n"
            "  --help           print this and exit\n"
            "Options take their value as the next argument or after '=' (--frames=60).\n",
            MAX_FRAMES, MAX_SIDE);
}

static int bad_option(const char *option, const char *value, const char *why)
{
    if (value != NULL)
        fprintf(stderr, "flame_demo: %s: '%s' %s\n", option, value, why);
    else
        fprintf(stderr, "flame_demo: %s: %s\n", option, why);
    usage(stderr);
    return 2;
}

/* A decimal integer in [lo, hi], nothing else (no sign for lo >= 0). */
static int parse_int(const char *s, long lo, long hi, long *out)
{
    char *end;
    long v;
    if (*s == '\0' || *s == ' ' || *s == '\t' || *s == '+')
        return -1;
    errno = 0;
    v = strtol(s, &end, 10);
    if (errno != 0 || *end != '\0' || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

static int parse_size(const char *s, int32_t *w, int32_t *h)
{
    char buf[64];
    char *x;
    long lw, lh;
    if (strlen(s) >= sizeof buf)
        return -1;
    strcpy(buf, s);
    x = strchr(buf, 'x');
    if (x == NULL)
        x = strchr(buf, 'X');
    if (x == NULL)
        return -1;
    *x = '\0';
    if (parse_int(buf, 1, MAX_SIDE, &lw) != 0 || parse_int(x + 1, 1, MAX_SIDE, &lh) != 0)
        return -1;
    if ((uint64_t)lw * (uint64_t)lh > MAX_PIXELS)
        return -1;
    *w = (int32_t)lw;
    *h = (int32_t)lh;
    return 0;
}

/* Tiles of the sheet and its size. */
static void sheet_layout(const options *o, uint32_t *tiles, uint32_t *cols, uint32_t *rows,
                         uint32_t *tile_w, uint32_t *tile_h, uint32_t *w, uint32_t *h)
{
    *tiles = (uint32_t)(o->frames - 1) / SHEET_EVERY + 1;
    *cols = *tiles < SHEET_COLUMNS ? *tiles : SHEET_COLUMNS;
    *rows = (*tiles + *cols - 1) / *cols;
    *tile_w = (uint32_t)o->width / 2 > 0 ? (uint32_t)o->width / 2 : 1;
    *tile_h = (uint32_t)o->height / 2 > 0 ? (uint32_t)o->height / 2 : 1;
    *w = *cols * *tile_w + (*cols - 1) * SHEET_GAP;
    *h = *rows * *tile_h + (*rows - 1) * SHEET_GAP;
}

/* Returns 0 to go on, 1 after --help, 2 after a bad option (message printed). */
static int parse_options(int argc, char **argv, options *o)
{
    int i;
    o->preset = "candle";
    o->scene = NULL;
    o->renderer = RENDERER_GL;
    o->frames = 240;
    o->width = 512;
    o->height = 512;
    o->fps = 24.0;
    o->seed = 1;
    o->threads = 1;
    o->out = "out";

    for (i = 1; i < argc; i++) {
        char name[32];
        const char *arg = argv[i];
        const char *value = NULL;
        const char *eq;

        if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            usage(stdout);
            return 1;
        }
        if (strncmp(arg, "--", 2) != 0)
            return bad_option(arg, NULL, "unexpected argument (options start with --)");
        eq = strchr(arg, '=');
        if (eq != NULL) {
            size_t n = (size_t)(eq - arg);
            if (n >= sizeof name)
                return bad_option(arg, NULL, "unknown option");
            memcpy(name, arg, n);
            name[n] = '\0';
            value = eq + 1;
        } else {
            if (strlen(arg) >= sizeof name)
                return bad_option(arg, NULL, "unknown option");
            strcpy(name, arg);
        }

        if (strcmp(name, "--preset") != 0 && strcmp(name, "--scene") != 0 &&
            strcmp(name, "--renderer") != 0 &&
            strcmp(name, "--frames") != 0 && strcmp(name, "--size") != 0 &&
            strcmp(name, "--fps") != 0 && strcmp(name, "--seed") != 0 &&
            strcmp(name, "--threads") != 0 &&
            strcmp(name, "--out") != 0)
            return bad_option(name, NULL, "unknown option");
        if (value == NULL) {
            if (i + 1 >= argc)
                return bad_option(name, NULL, "needs a value");
            value = argv[++i];
        }

        if (strcmp(name, "--scene") == 0) {
            o->scene = value;
        } else if (strcmp(name, "--preset") == 0) {
            int32_t k, n = flame_preset_count();
            for (k = 0; k < n; k++)
                if (strcmp(value, flame_preset_name(k)) == 0)
                    break;
            if (k == n)
                return bad_option(name, value, "is not a preset (see the list below)");
            o->preset = flame_preset_name(k);
        } else if (strcmp(name, "--renderer") == 0) {
            if (strcmp(value, "gl") == 0)
                o->renderer = RENDERER_GL;
            else if (strcmp(value, "cpu") == 0)
                o->renderer = RENDERER_CPU;
            else
                return bad_option(name, value, "is not a renderer: use gl or cpu");
        } else if (strcmp(name, "--frames") == 0) {
            long v;
            if (parse_int(value, 1, MAX_FRAMES, &v) != 0)
                return bad_option(name, value, "is not an integer in 1..1000000");
            o->frames = (int32_t)v;
        } else if (strcmp(name, "--threads") == 0) {
            long v;
            if (parse_int(value, 1, 64, &v) != 0)
                return bad_option(name, value, "is not an integer in 1..64");
            o->threads = (int32_t)v;
        } else if (strcmp(name, "--size") == 0) {
            if (parse_size(value, &o->width, &o->height) != 0)
                return bad_option(name, value,
                                  "is not WxH with W, H in 1..65536 and W*H <= 2^28");
        } else if (strcmp(name, "--fps") == 0) {
            char *end;
            double v;
            errno = 0;
            v = strtod(value, &end);
            if (*value == '\0' || *end != '\0' || errno != 0 || !(v > 0.0) || !(v <= 1e6))
                return bad_option(name, value, "is not a number in (0, 1e6]");
            o->fps = v;
        } else if (strcmp(name, "--seed") == 0) {
            char *end;
            unsigned long long v;
            if (*value < '0' || *value > '9')
                return bad_option(name, value, "is not an integer in 0..2^64-1");
            errno = 0;
            v = strtoull(value, &end, 10);
            if (*end != '\0' || errno != 0)
                return bad_option(name, value, "is not an integer in 0..2^64-1");
            o->seed = (uint64_t)v;
        } else { /* --out */
            if (*value == '\0')
                return bad_option(name, value, "is empty: name a directory");
            o->out = value;
        }
    }

    {
        uint32_t tiles, cols, rows, tw, th, sw, sh;
        sheet_layout(o, &tiles, &cols, &rows, &tw, &th, &sw, &sh);
        if ((uint64_t)sw * sh > MAX_PIXELS)
            return bad_option("--frames", NULL,
                              "too many frames for this --size: the sheet would exceed "
                              "2^28 pixels");
    }
    return 0;
}

/* ---- files ---------------------------------------------------------------- */

/* mkdir -p. Returns 0, or -1 with errno set. */
static int make_dirs(const char *path)
{
    char *buf = malloc(strlen(path) + 1);
    char *p;
    struct stat st;
    int rc = 0;
    if (buf == NULL)
        return -1;
    strcpy(buf, path);
    for (p = buf + 1; ; p++) {
        if (*p == '/' || *p == '\0') {
            char c = *p;
            *p = '\0';
            if (mkdir(buf, 0777) != 0 && errno != EEXIST) {
                rc = -1;
                break;
            }
            *p = c;
            if (c == '\0')
                break;
        }
    }
    if (rc == 0) {
        if (stat(path, &st) != 0)
            rc = -1;
        else if (!S_ISDIR(st.st_mode)) {
            errno = ENOTDIR;
            rc = -1;
        }
    }
    free(buf);
    return rc;
}

/* ---- the OSMesa renderer -------------------------------------------------- */

typedef struct gl_renderer {
    OSMesaContext ctx;
    float *buffer; /* width * height RGBA floats, row 0 at the bottom */
    int32_t width, height;
    flame_vertex *mesh;
    uint32_t mesh_capacity; /* in vertices */
} gl_renderer;

/* An OSMesa context on a float RGBA buffer, set up to add fragments without
   clamping or depth test (the paper's accumulation, section 3). */
static int gl_open(gl_renderer *g, int32_t width, int32_t height)
{
    static const int attribs[] = {OSMESA_FORMAT,     OSMESA_RGBA,
                                  OSMESA_DEPTH_BITS, 0,
                                  OSMESA_STENCIL_BITS, 0,
                                  OSMESA_ACCUM_BITS, 0,
                                  OSMESA_PROFILE,    OSMESA_COMPAT_PROFILE,
                                  0};
    memset(g, 0, sizeof *g);
    g->width = width;
    g->height = height;
    g->ctx = OSMesaCreateContextAttribs(attribs, NULL);
    if (g->ctx == NULL) {
        fprintf(stderr, "flame_demo: OSMesaCreateContextAttribs failed\n");
        return -1;
    }
    g->buffer = malloc((size_t)width * (size_t)height * 4 * sizeof(float));
    if (g->buffer == NULL) {
        fprintf(stderr, "flame_demo: out of memory for a %dx%d float buffer\n", width, height);
        return -1;
    }
    if (!OSMesaMakeCurrent(g->ctx, g->buffer, GL_FLOAT, width, height)) {
        fprintf(stderr, "flame_demo: OSMesaMakeCurrent failed for a %dx%d GL_FLOAT buffer\n",
                width, height);
        return -1;
    }
    if (flame_gl_additive_state(width, height) != 0) {
        fprintf(stderr, "flame_demo: OpenGL setup failed\n");
        return -1;
    }
    return 0;
}

static void gl_close(gl_renderer *g)
{
    if (g->ctx != NULL)
        OSMesaDestroyContext(g->ctx);
    free(g->buffer);
    free(g->mesh);
    memset(g, 0, sizeof *g);
}

/* Draw f's mesh for cam; rgba gets 8-bit RGBA, top row first, 4*width stride.
   Returns 0; 1 for a library error, in *r (flame_last_error says why); -1 for
   any other error, with a message printed. */
static int gl_render(gl_renderer *g, flame_t *f, const flame_camera *cam, uint8_t *rgba,
                     flame_result *r)
{
    uint32_t count = 0;
    int32_t x, y;

    *r = flame_build_mesh(f, cam, NULL, 0, &count);
    if (*r != FLAME_OK)
        return 1;
    if (count > g->mesh_capacity) {
        /* Grow only when needed, with headroom so a growing flame does not
           reallocate every frame. */
        uint64_t want = (uint64_t)count + count / 2;
        flame_vertex *m;
        if (want > (uint64_t)INT32_MAX)
            want = (uint64_t)count;
        m = realloc(g->mesh, (size_t)want * sizeof *m);
        if (m == NULL) {
            fprintf(stderr, "flame_demo: out of memory for %u vertices\n", (unsigned)count);
            return -1;
        }
        g->mesh = m;
        g->mesh_capacity = (uint32_t)want;
    }
    if (count > 0) {
        *r = flame_build_mesh(f, cam, g->mesh, g->mesh_capacity, &count);
        if (*r != FLAME_OK)
            return 1;
    }
    if (count > (uint32_t)INT32_MAX) {
        fprintf(stderr, "flame_demo: %u vertices are more than glDrawArrays takes\n",
                (unsigned)count);
        return -1;
    }

    /* render.accumulate: 1 adds the triangles (the paper), 0 lets each replace
       what lies under it in submission order (paper Fig. 16). */
    {
        double accumulate = 1.0;
        *r = flame_get_param(f, FLAME_PARAM_RENDER_ACCUMULATE, &accumulate);
        if (*r != FLAME_OK)
            return 1;
        if (accumulate != 0.0)
            glEnable(GL_BLEND);
        else
            glDisable(GL_BLEND);
    }
    glClear(GL_COLOR_BUFFER_BIT);
    glMatrixMode(GL_PROJECTION);
    glLoadMatrixf(cam->proj);
    glMatrixMode(GL_MODELVIEW);
    glLoadMatrixf(cam->view);
    if (count > 0) {
        glVertexPointer(3, GL_FLOAT, (GLsizei)sizeof(flame_vertex), g->mesh[0].position);
        glColorPointer(3, GL_FLOAT, (GLsizei)sizeof(flame_vertex), g->mesh[0].color);
        glDrawArrays(GL_TRIANGLES, 0, (GLsizei)count);
    }
    glFinish();
    if (glGetError() != GL_NO_ERROR) {
        fprintf(stderr, "flame_demo: OpenGL drawing failed\n");
        return -1;
    }

    /* OSMesa's row 0 is the bottom; the image's row 0 is the top. */
    for (y = 0; y < g->height; y++) {
        const float *src = g->buffer + (size_t)(g->height - 1 - y) * (size_t)g->width * 4;
        uint8_t *dst = rgba + (size_t)y * (size_t)g->width * 4;
        for (x = 0; x < g->width; x++) {
            uint8_t rr = flame_gl_to_byte(src[4 * x + 0]);
            uint8_t gg = flame_gl_to_byte(src[4 * x + 1]);
            uint8_t bb = flame_gl_to_byte(src[4 * x + 2]);
            uint8_t a = rr > gg ? rr : gg;
            dst[4 * x + 0] = rr;
            dst[4 * x + 1] = gg;
            dst[4 * x + 2] = bb;
            dst[4 * x + 3] = a > bb ? a : bb;
        }
    }
    return 0;
}

/* ---- the contact sheet ---------------------------------------------------- */

typedef struct sheet {
    uint8_t *pixels; /* width * height RGBA, opaque */
    uint32_t width, height, tile_w, tile_h, cols, rows, tiles;
} sheet;

static int sheet_open(sheet *s, const options *o)
{
    size_t i, n;
    sheet_layout(o, &s->tiles, &s->cols, &s->rows, &s->tile_w, &s->tile_h, &s->width,
                 &s->height);
    n = (size_t)s->width * s->height;
    s->pixels = malloc(n * 4);
    if (s->pixels == NULL) {
        fprintf(stderr, "flame_demo: out of memory for a %ux%u sheet\n", (unsigned)s->width,
                (unsigned)s->height);
        return -1;
    }
    for (i = 0; i < n; i++) { /* the gaps and any empty tile: dark grey */
        s->pixels[4 * i + 0] = 40;
        s->pixels[4 * i + 1] = 40;
        s->pixels[4 * i + 2] = 40;
        s->pixels[4 * i + 3] = 255;
    }
    return 0;
}

/* Put a frame, halved with a 2x2 box filter, into tile `tile` (row-major).
   The sheet is for looking at: it is opaque, the flame over black. */
static void sheet_put(sheet *s, uint32_t tile, const uint8_t *rgba, int32_t width,
                      int32_t height)
{
    uint32_t x0 = (tile % s->cols) * (s->tile_w + SHEET_GAP);
    uint32_t y0 = (tile / s->cols) * (s->tile_h + SHEET_GAP);
    uint32_t x, y;
    for (y = 0; y < s->tile_h; y++) {
        uint8_t *dst = s->pixels + ((size_t)(y0 + y) * s->width + x0) * 4;
        for (x = 0; x < s->tile_w; x++) {
            unsigned sum[3] = {0, 0, 0}, n = 0, c;
            uint32_t dx, dy;
            for (dy = 0; dy < 2; dy++) {
                uint32_t sy = 2 * y + dy;
                if (sy >= (uint32_t)height)
                    continue;
                for (dx = 0; dx < 2; dx++) {
                    uint32_t sx = 2 * x + dx;
                    const uint8_t *p;
                    if (sx >= (uint32_t)width)
                        continue;
                    p = rgba + ((size_t)sy * (size_t)width + sx) * 4;
                    for (c = 0; c < 3; c++)
                        sum[c] += p[c];
                    n++;
                }
            }
            for (c = 0; c < 3; c++)
                dst[4 * x + c] = (uint8_t)((sum[c] + n / 2) / n);
            dst[4 * x + 3] = 255;
        }
    }
}

/* ---- main ------------------------------------------------------------------ */

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e3 + (double)ts.tv_nsec * 1e-6;
}

static int library_error(const flame_t *f, const char *call, flame_result r)
{
    fprintf(stderr, "flame_demo: %s: %s: %s\n", call, flame_result_string(r),
            flame_last_error(f));
    return 1;
}

/* The whole file as a NUL-terminated string (malloc'd), or NULL with errno set. */
static char *read_file(const char *name)
{
    FILE *in = fopen(name, "rb");
    char *text = NULL;
    size_t size = 0, used = 0, n;
    if (in == NULL)
        return NULL;
    do {
        if (used + 4096 + 1 > size) {
            char *bigger = realloc(text, size = 2 * size + 4096 + 1);
            if (bigger == NULL) {
                free(text);
                fclose(in);
                errno = ENOMEM;
                return NULL;
            }
            text = bigger;
        }
        n = fread(text + used, 1, 4096, in);
        used += n;
    } while (n == 4096);
    if (ferror(in)) {
        free(text);
        fclose(in);
        errno = EIO;
        return NULL;
    }
    fclose(in);
    text[used] = '\0';
    return text;
}

int main(int argc, char **argv)
{
    options o;
    char *scene_text = NULL;
    flame_config cfg;
    flame_camera cam;
    flame_t *f = NULL;
    gl_renderer gl;
    sheet sh;
    uint8_t *image = NULL;
    char *path = NULL;
    size_t path_size;
    double dt, total_ms = 0.0;
    int32_t i;
    flame_result r;
    int rc = 1;
    char err[512];

    memset(&gl, 0, sizeof gl);
    memset(&sh, 0, sizeof sh);

    switch (parse_options(argc, argv, &o)) {
    case 0: break;
    case 1: return 0;
    default: return 2;
    }
    dt = 1.0 / o.fps;

    if (make_dirs(o.out) != 0) {
        fprintf(stderr, "flame_demo: --out %s: cannot create the directory: %s\n", o.out,
                strerror(errno));
        return 1;
    }
    path_size = strlen(o.out) + 32;
    path = malloc(path_size);
    image = malloc((size_t)o.width * (size_t)o.height * 4);
    if (path == NULL || image == NULL) {
        fprintf(stderr, "flame_demo: out of memory for a %dx%d image\n", o.width, o.height);
        goto done;
    }
    if (sheet_open(&sh, &o) != 0)
        goto done;

    flame_config_init(&cfg);
    cfg.preset = o.preset;
    cfg.seed = o.seed;
    if (o.scene) {
        scene_text = read_file(o.scene);
        if (scene_text == NULL) {
            fprintf(stderr, "flame_demo: --scene %s: cannot read it: %s\n", o.scene, strerror(errno));
            goto done;
        }
        cfg.scene_text = scene_text;
    }
    r = flame_create(&cfg, &f);
    if (r != FLAME_OK) {
        rc = library_error(NULL, "flame_create", r);
        goto done;
    }
    r = flame_set_threads(f, (uint32_t)o.threads);
    if (r != FLAME_OK) {
        rc = library_error(f, "flame_set_threads", r);
        goto done;
    }
    r = flame_default_camera(f, (float)o.width / (float)o.height, &cam);
    if (r != FLAME_OK) {
        rc = library_error(f, "flame_default_camera", r);
        goto done;
    }
    if (o.renderer == RENDERER_GL && gl_open(&gl, o.width, o.height) != 0)
        goto done;

    printf("flame3d %s: %s %s, renderer %s, %d frames of %dx%d, %g steps/s, seed %llu, "
           "%d thread%s\n",
           flame_version_string(), o.scene ? "scene" : "preset", o.scene ? o.scene : o.preset,
           o.renderer == RENDERER_GL ? "gl" : "cpu",
           o.frames, o.width, o.height, o.fps, (unsigned long long)o.seed, o.threads,
           o.threads == 1 ? "" : "s");

    for (i = 0; i < o.frames; i++) {
        double t0, t1, t2;
        t0 = now_ms();
        r = flame_step(f, dt);
        if (r != FLAME_OK) {
            rc = library_error(f, "flame_step", r);
            goto done;
        }
        t1 = now_ms();
        if (o.renderer == RENDERER_GL) {
            int g = gl_render(&gl, f, &cam, image, &r);
            if (g == 1) {
                rc = library_error(f, "flame_build_mesh", r);
                goto done;
            }
            if (g != 0)
                goto done;
        } else {
            r = flame_render_rgba(f, &cam, image, o.width, o.height, 4 * o.width);
            if (r != FLAME_OK) {
                rc = library_error(f, "flame_render_rgba", r);
                goto done;
            }
        }
        t2 = now_ms();
        total_ms += t2 - t0;
        printf("frame %04d  particles %6u  step %7.2f ms  render %7.2f ms  total %7.2f ms\n", i,
               (unsigned)flame_particle_count(f), t1 - t0, t2 - t1, t2 - t0);
        fflush(stdout);

        snprintf(path, path_size, "%s/frame_%04d.png", o.out, i);
        if (write_png_rgba(path, image, (uint32_t)o.width, (uint32_t)o.height,
                           (size_t)o.width * 4, err, sizeof err) != 0) {
            fprintf(stderr, "flame_demo: %s\n", err);
            goto done;
        }
        if (i % SHEET_EVERY == 0)
            sheet_put(&sh, (uint32_t)(i / SHEET_EVERY), image, o.width, o.height);
    }

    snprintf(path, path_size, "%s/sheet.png", o.out);
    if (write_png_rgba(path, sh.pixels, sh.width, sh.height, (size_t)sh.width * 4, err,
                       sizeof err) != 0) {
        fprintf(stderr, "flame_demo: %s\n", err);
        goto done;
    }
    printf("wrote %d frames and sheet.png (%ux%u, %u tiles) to %s; mean %.2f ms a frame\n",
           o.frames, (unsigned)sh.width, (unsigned)sh.height, (unsigned)sh.tiles, o.out,
           total_ms / o.frames);
    rc = 0;

done:
    gl_close(&gl);
    flame_destroy(f);
    free(sh.pixels);
    free(image);
    free(path);
    free(scene_text);
    return rc;
}
