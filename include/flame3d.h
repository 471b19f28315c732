/*
 * flame3d: 3D flames from a vortex field and particles, after Takakura et al.,
 * "3D CG Simulation of Flames" (1994).
 *
 * This header is the whole public API and its reference manual. It is C99 and
 * also valid C++. Every call takes and returns fixed-width types, pointers and
 * enums pinned to 32 bits, so it can be called from ctypes, LuaJIT and other
 * FFIs without macros.
 *
 * Units: lengths are scene units (the presets use about 1 unit for a candle
 * flame's height), times are seconds, speeds are units per second. +y is up.
 *
 * Ownership: the library allocates and frees the flame; every output buffer is
 * the caller's, with its size given explicitly. Strings returned by the library
 * are static, except flame_last_error(), which stays valid until the next call
 * on the same handle.
 *
 * Errors: every fallible call returns a flame_result (FLAME_OK = 0). A call
 * that fails leaves the flame exactly as it was and sets a message naming the
 * argument and the allowed range, read with flame_last_error().
 *
 * Threads: different handles may be used from different threads at once; one
 * handle must be used from one thread at a time. The library has no global
 * state except the per-thread message of a failed flame_create().
 *
 * Allocation: flame_create() reserves everything; flame_step() and
 * flame_render_rgba() allocate nothing afterwards.
 */
#ifndef FLAME3D_H
#define FLAME3D_H

#include <stdint.h>
#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(_WIN32) && defined(FLAME_BUILDING_SHARED)
#define FLAME_API __declspec(dllexport)
#elif defined(__GNUC__) && defined(FLAME_BUILDING)
#define FLAME_API __attribute__((visibility("default")))
#else
#define FLAME_API
#endif

/* ---- Version ------------------------------------------------------------ */

#define FLAME_VERSION_MAJOR 0
#define FLAME_VERSION_MINOR 4
#define FLAME_VERSION_PATCH 0
/** The version this header belongs to: MAJOR*10000 + MINOR*100 + PATCH. */
#define FLAME_VERSION_NUMBER \
    (FLAME_VERSION_MAJOR * 10000 + FLAME_VERSION_MINOR * 100 + FLAME_VERSION_PATCH)

/** The version of the library linked at run time, as FLAME_VERSION_NUMBER. */
FLAME_API uint32_t flame_version_number(void);
/** The version of the library linked at run time, "MAJOR.MINOR.PATCH". Static. */
FLAME_API const char *flame_version_string(void);

/* ---- Results and errors ------------------------------------------------- */

/** An opaque flame: its vortex field, particles, parameters and scratch. */
typedef struct flame flame_t;

/** Result of every fallible call. Values are stable and never renumbered. */
typedef enum flame_result {
    FLAME_OK = 0,                   /**< success */
    FLAME_ERR_INVALID_ARGUMENT = 1, /**< NULL, out of range, NaN, wrong size */
    FLAME_ERR_OUT_OF_MEMORY = 2,    /**< an allocation at creation failed */
    FLAME_ERR_NOT_FOUND = 3,        /**< unknown preset or parameter name */
    FLAME_ERR_PARSE = 4,            /**< text that could not be parsed */
    FLAME_ERR_INTERNAL = 5,         /**< a bug: please report it */
    FLAME_RESULT_FORCE32 = 0x7fffffff
} flame_result;

/** A static English name for a result, e.g. "invalid argument". Never NULL. */
FLAME_API const char *flame_result_string(flame_result r);

/**
 * The message of f's last failed call, "" if none has failed. With f == NULL:
 * the message of this thread's last failed call that takes no flame
 * (flame_create, flame_param_find, flame_param_info, flame_camera_look_at) or
 * was given f == NULL. Valid until the next failing call of the same kind.
 */
FLAME_API const char *flame_last_error(const flame_t *f);

/* ---- Creation ----------------------------------------------------------- */

/**
 * The host's memory for a flame (flame_config.mem_alloc, mem_free; libjxl's
 * memory manager, zstd's customMem): mem_alloc returns `size` bytes aligned as
 * malloc aligns them, or NULL when it has none (the call then fails with
 * FLAME_ERR_OUT_OF_MEMORY and changes nothing); mem_free gives back a block
 * mem_alloc returned (never NULL). Both get the config's mem_user. They are
 * called during flame_create() and flame_destroy() and the calls that say
 * they may allocate (flame_set_param of vortex.count, flame_set_threads,
 * flame_set_task_callbacks, and a failing call's message), on the thread
 * making the call; never by flame_step() or the renders.
 */
typedef void *flame_alloc_fn(void *user, size_t size);
typedef void flame_free_fn(void *user, void *block);

/**
 * Creation options. Always fill with flame_config_init() first, then change
 * fields: new fields are appended at the end in later versions, and
 * struct_size tells the library which fields the caller knows.
 */
typedef struct flame_config {
    uint32_t struct_size;   /**< sizeof(flame_config); set by flame_config_init */
    uint32_t max_particles; /**< particle capacity, reserved at creation;
                                 1 .. 16777216, default 16384. Births beyond it
                                 are dropped and counted (flame_stats.dropped).
                                 About 650 bytes a particle of address space,
                                 written (and so resident) only as far as the
                                 flame uses it: its particles' own 48 bytes
                                 up to three times over, as their window
                                 moves through its storage. */
    uint64_t seed;          /**< any value; same seed, same flame. Default 1. */
    const char *preset;     /**< NULL or "candle" (default), "bonfire";
                                 see flame_preset_name(). Read only during
                                 flame_create(); need not outlive it. */
    /* ---- 0.2 ---- */
    const char *scene_text; /**< NULL, or a scene in TOML (docs/scenes.md); when
                                 set it wins over preset. A bad scene is refused
                                 with FLAME_ERR_PARSE and a message giving the
                                 line, the column and what was expected. Read
                                 only during flame_create(). */
    /* ---- 0.3 ---- */
    flame_alloc_fn *mem_alloc; /**< NULL (default): the C++ runtime's operator
                                    new. Else, with mem_free (both or neither),
                                    where every block the flame keeps comes
                                    from: its particles, scratch, scene, pool
                                    and messages, until flame_destroy() gives
                                    them all back. Not from it: a scene text's
                                    parse (freed before flame_create returns),
                                    the built-in presets (made once a process,
                                    shared), the pool's threads themselves
                                    (their stacks, the C++ runtime's state of
                                    each) and flame_create's own messages. */
    flame_free_fn *mem_free;   /**< with mem_alloc */
    void *mem_user;            /**< passed to both; may be NULL */
} flame_config;

/** Fill cfg with the defaults and set cfg->struct_size. cfg NULL: no-op. */
FLAME_API void flame_config_init(flame_config *cfg);

/**
 * Create a flame at t = 0. cfg NULL means the defaults. On success *out is the
 * new flame; on failure *out is set to NULL (when out is not NULL) and
 * flame_last_error(NULL) says why. A struct_size smaller than this version's
 * is accepted (missing fields take defaults); a larger one is refused.
 */
FLAME_API flame_result flame_create(const flame_config *cfg, flame_t **out);

/** Free a flame and everything it owns. NULL is a no-op. */
FLAME_API void flame_destroy(flame_t *f);

/**
 * Go back to t = 0 with the same seed and the current parameters: no
 * particles, the vortex field's first generation redrawn from the seed.
 */
FLAME_API flame_result flame_reset(flame_t *f);

/**
 * Advance the simulation by dt >= 0 seconds (finite). The interval is split
 * into equal substeps of at most sim.max_substep seconds (and at most the
 * shortest vortex lifetime), each integrated by sim.integrator (explicit
 * Euler as in the paper, the midpoint rule (the default) or RK4). Runs on
 * the flame's threads (flame_set_threads) and allocates nothing.
 * Particles are born and die at their exact times inside a substep. dt = 0
 * does nothing. Usually 1/24 s (one step of the paper) or one frame.
 */
FLAME_API flame_result flame_step(flame_t *f, double dt);

/* ---- Presets ------------------------------------------------------------ */

/** Number of built-in presets (at least 2: "candle", "bonfire"). */
FLAME_API int32_t flame_preset_count(void);
/** Name of preset index (0 .. count-1), or NULL when out of range. Static. */
FLAME_API const char *flame_preset_name(int32_t index);

/* ---- Parameters ----------------------------------------------------------
 *
 * Tunable physics. Each parameter has a stable id (the enum below, never
 * renumbered) and a stable name (used by FFI users and scene files). Values are
 * doubles; integer parameters refuse non-integers. Every value outside its
 * bounds, NaN or infinite is refused with FLAME_ERR_INVALID_ARGUMENT and the
 * old value kept. A change takes effect at the next step or render; the
 * vortex.* ranges apply to vortices born after the change. The default listed
 * is the "candle" preset's value; other presets start from their own values.
 */
typedef enum flame_param {
    /** "sim.max_substep": longest substep, seconds. [1e-6, 1], default 1/24. */
    FLAME_PARAM_SIM_MAX_SUBSTEP = 0,
    /** "particle.lifetime": T_p, seconds a particle lives (paper: 10 steps).
        [1e-3, 3600], default 10/24. Applies to particles born afterwards. */
    FLAME_PARAM_PARTICLE_LIFETIME = 1,
    /** "emit.rate": particles born per second. [0, 1e7]. Candle 192 (8 per
        paper step of 1/24 s). */
    FLAME_PARAM_EMIT_RATE = 2,
    /** "emit.grid": N, the emitter is an N x N grid of points (paper Fig. 9);
        particle k starts at grid point k mod N^2. Integer [1, 1024]. */
    FLAME_PARAM_EMIT_GRID = 3,
    /** "emit.size": side of the square emitter region (horizontal), units.
        [0, 1e4]. 0 is a point source. */
    FLAME_PARAM_EMIT_SIZE = 4,
    /** "emit.jitter": random offset of each emission inside its grid cell, as
        a fraction of the cell. [0, 1]; 0 = exact grid points. */
    FLAME_PARAM_EMIT_JITTER = 5,
    /** "buoyancy.k": F_a = k * e(t) * U, units/s per unit of temperature.
        [-1e4, 1e4]. */
    FLAME_PARAM_BUOYANCY_K = 6,
    /** "temperature.max": e_max, the peak virtual temperature. [0, 1e6]. */
    FLAME_PARAM_TEMPERATURE_MAX = 7,
    /** "temperature.curve": 0 = the paper's e = e_max exp(t/T_p - 1), rising
        to e_max at death; 1 = the paper's curve times (1 - (t/T_p)^4), which
        fades continuously to zero at death. Integer {0, 1}. */
    FLAME_PARAM_TEMPERATURE_CURVE = 8,
    /** "interaction.k": k_r of the diffusion force F_r = k_r sum (P_n-P_m)/|P_n-P_m|,
        units/s per pair. Signed: > 0 spreads the flame, < 0 draws it
        together. [-1e3, 1e3]. */
    FLAME_PARAM_INTERACTION_K = 9,
    /** "vortex.count": number of random vortices, each reborn at the end of
        its life. Integer [0, 4096]. */
    FLAME_PARAM_VORTEX_COUNT = 10,
    /** "vortex.radius_min": least initial outer radius R(0), units. [1e-4, 1e4];
        must not exceed vortex.radius_max. */
    FLAME_PARAM_VORTEX_RADIUS_MIN = 11,
    /** "vortex.radius_max": greatest initial outer radius R(0). [1e-4, 1e4]. */
    FLAME_PARAM_VORTEX_RADIUS_MAX = 12,
    /** "vortex.core_ratio": core radius r_c as a fraction of R(0).
        [0.01, 0.99]. */
    FLAME_PARAM_VORTEX_CORE_RATIO = 13,
    /** "vortex.speed_min": least initial peak speed v(0), units/s. [0, 1e4];
        must not exceed vortex.speed_max. */
    FLAME_PARAM_VORTEX_SPEED_MIN = 14,
    /** "vortex.speed_max": greatest initial peak speed v(0). [0, 1e4]. */
    FLAME_PARAM_VORTEX_SPEED_MAX = 15,
    /** "vortex.lifetime_min": least vortex lifetime T, seconds. [1e-3, 1e6];
        must not exceed vortex.lifetime_max. */
    FLAME_PARAM_VORTEX_LIFETIME_MIN = 16,
    /** "vortex.lifetime_max": greatest vortex lifetime T. [1e-3, 1e6]. */
    FLAME_PARAM_VORTEX_LIFETIME_MAX = 17,
    /** "color.r": red of C_max, the colour of a particle at or above
        color.threshold. Linear, 1 = full scale. [0, 1e3]. */
    FLAME_PARAM_COLOR_R = 18,
    /** "color.g": green of C_max. [0, 1e3]. */
    FLAME_PARAM_COLOR_G = 19,
    /** "color.b": blue of C_max. [0, 1e3]. */
    FLAME_PARAM_COLOR_B = 20,
    /** "color.threshold": e_s, C = C_max min(e / e_s, 1). [1e-9, 1e6]. */
    FLAME_PARAM_COLOR_THRESHOLD = 21,
    /** "render.radius": radius of each particle's fan of triangles, units.
        [1e-6, 1e4]. Too small leaves gaps (paper Fig. 15). */
    FLAME_PARAM_RENDER_RADIUS = 22,
    /** "render.triangles": K, triangles per particle (paper: 10).
        Integer [3, 64]. */
    FLAME_PARAM_RENDER_TRIANGLES = 23,
    /** "particle.lifetime_jitter": each particle's lifetime is drawn uniformly
        in T_p (1 +- jitter/2), so the mean stays T_p and the flame's tip is
        ragged rather than cut straight. [0, 1], candle 0.5; 0 is the paper. */
    FLAME_PARAM_PARTICLE_LIFETIME_JITTER = 24,
    /** "wind.x": a constant wind, world space, units/s (effect WIND; it is
        turned into the flame's frame by flame_set_transform's matrix).
        [-1e4, 1e4], default 0. */
    FLAME_PARAM_WIND_X = 25,
    /** "wind.y": the wind's world y, as wind.x. [-1e4, 1e4], default 0. */
    FLAME_PARAM_WIND_Y = 26,
    /** "wind.z": the wind's world z, as wind.x. [-1e4, 1e4], default 0. */
    FLAME_PARAM_WIND_Z = 27,
    /** "vortex.drift": upward speed at which random vortices are carried by
        the updraft, units/s (effect VORTEX_DRIFT). [-1e4, 1e4], default 0. */
    FLAME_PARAM_VORTEX_DRIFT = 28,
    /** "fixed.speed_scale": factor on every fixed vortex's speed (the
        updraft's strength). [0, 1e3], default 1. */
    FLAME_PARAM_FIXED_SPEED_SCALE = 29,
    /** "render.accumulate": 1 = triangles add up (paper Fig. 12); 0 = each
        triangle replaces what lies under it, in submission order (the flat
        look of paper Fig. 16). Integer {0, 1}, default 1. */
    FLAME_PARAM_RENDER_ACCUMULATE = 30,
    /** "sim.integrator": 0 = explicit Euler (the paper), 1 = second-order
        Runge-Kutta (midpoint), 2 = classic fourth-order Runge-Kutta. Stages
        see the field at their own times; births and deaths keep theirs.
        Integer [0, 2], default 1: the accuracy study (docs/accuracy.md)
        found RK2 at the paper's 1/24 s the cheapest way under 1/255 image
        error; 0 is the paper's own scheme. */
    FLAME_PARAM_SIM_INTEGRATOR = 31,
    /** "interaction.theta": 0 = the exact all-pairs sum; > 0 = Barnes-Hut on an
        octree, a cell of size s seen from distance d acting as its particle
        count at its centroid when s / d < theta; where the CPU has AVX-512
        its pairs' lengths are within 2^-14 (their directions exact), far
        below theta's error. Deterministic. [0, 2], default 0. */
    FLAME_PARAM_INTERACTION_THETA = 32,
    /** "render.samples": samples per pixel on a fixed pattern, averaged:
        1 = the pixel centre (as OpenGL), 4 = a rotated grid, 16 = a 4 x 4
        grid, any other count = a fixed low-discrepancy (R2) pattern.
        Integer [1, 16], default 1. */
    FLAME_PARAM_RENDER_SAMPLES = 33,
    FLAME_PARAM_FORCE32 = 0x7fffffff
} flame_param;

/** Number of parameters; ids are 0 .. count-1. */
FLAME_API int32_t flame_param_count(void);
/** Id of the parameter called name (e.g. "buoyancy.k"). FLAME_ERR_NOT_FOUND if none. */
FLAME_API flame_result flame_param_find(const char *name, int32_t *param);
/**
 * Name (static), bounds and default of a parameter. Any output pointer may be
 * NULL. FLAME_ERR_INVALID_ARGUMENT for an unknown id.
 */
FLAME_API flame_result flame_param_info(int32_t param, const char **name, double *min_value,
                                        double *max_value, double *default_value);
/** Set a parameter; refused, with the old value kept, when out of bounds. */
FLAME_API flame_result flame_set_param(flame_t *f, int32_t param, double value);
/** Read a parameter's current value. */
FLAME_API flame_result flame_get_param(const flame_t *f, int32_t param, double *value);

/* ---- Camera ------------------------------------------------------------- */

/**
 * A camera: view (world -> eye) and proj (eye -> clip) matrices, column-major
 * 4x4 with OpenGL conventions, so they can be loaded with glLoadMatrixf or
 * passed to a shader as they are.
 */
typedef struct flame_camera {
    float view[16];
    float proj[16];
} flame_camera;

/**
 * Fill cam as gluLookAt(eye, target, up) and gluPerspective(fov_y_degrees,
 * aspect, z_near, z_far). fov in (0, 180), aspect > 0, 0 < z_near < z_far,
 * eye != target, up not parallel to the view direction, all finite; also
 * refused: values whose matrices overflow float (e.g. fov 1e-37 degrees).
 */
FLAME_API flame_result flame_camera_look_at(flame_camera *cam, const float eye[3],
                                            const float target[3], const float up[3],
                                            float fov_y_degrees, float aspect, float z_near,
                                            float z_far);

/** The preset's camera framing the whole flame, for width/height = aspect > 0. */
FLAME_API flame_result flame_default_camera(const flame_t *f, float aspect, flame_camera *cam);

/* ---- Rendering ---------------------------------------------------------- */

/**
 * Render the flame into rgba (8 bits a channel, R,G,B,A order), overwriting
 * every pixel of the width x height image. Row 0 is the top row; rows are
 * stride_bytes apart (>= 4 * width). Each particle becomes a camera-facing fan
 * of render.triangles triangles of radius render.radius, its colour at the
 * centre and black at the rim, Gouraud shaded and added up in float with no
 * depth test (paper 3); R,G,B are the sums clamped to [0, 1] and rounded to
 * 0..255, A = max(R, G, B): the image is premultiplied light, to composite
 * with (ONE, ONE_MINUS_SRC_ALPHA) or add; a viewer that takes PNG alpha as
 * straight shows dim edges as grey. OpenGL's rasterisation rules: pixel centres, the
 * top-left fill rule, clipping at the near and far planes. width and height in
 * [1, 65536], width * height <= 2^28.
 */
FLAME_API flame_result flame_render_rgba(flame_t *f, const flame_camera *cam, uint8_t *rgba,
                                         int32_t width, int32_t height, int32_t stride_bytes);

/**
 * The same image as flame_render_rgba before its 8-bit conversion: R, G, B
 * are the unclamped linear sums (for callers who tone-map), A = max(R, G, B).
 * 4 floats a pixel, row 0 the top row, rows stride_bytes apart (>= 16 *
 * width, a multiple of 4); rgba must be aligned for float. Same limits as
 * flame_render_rgba.
 */
FLAME_API flame_result flame_render_float(flame_t *f, const flame_camera *cam, float *rgba,
                                          int32_t width, int32_t height, int32_t stride_bytes);

/** A vertex of the exported mesh: world position and linear RGB colour. */
typedef struct flame_vertex {
    float position[3];
    float color[3];
} flame_vertex;

/**
 * Export the triangles flame_render_rgba draws for cam, 3 vertices each, in
 * world space: draw them additively (glBlendFunc(GL_ONE, GL_ONE), no depth
 * test, no colour clamping) to get the same image. *count receives the number
 * of vertices. vertices NULL: count only. capacity (in vertices) too small:
 * FLAME_ERR_INVALID_ARGUMENT with *count set to the size needed.
 */
FLAME_API flame_result flame_build_mesh(flame_t *f, const flame_camera *cam,
                                        flame_vertex *vertices, uint32_t capacity,
                                        uint32_t *count);

/* ---- State -------------------------------------------------------------- */

/** Number of live particles; 0 for NULL. */
FLAME_API uint32_t flame_particle_count(const flame_t *f);

/**
 * Copy the live particles, oldest first: positions_xyz gets 3 floats each
 * (world units), temperatures gets e(t) each. Either array may be NULL.
 * capacity is in particles; too small: FLAME_ERR_INVALID_ARGUMENT with *count
 * set to the number needed. count must not be NULL.
 */
FLAME_API flame_result flame_get_particles(const flame_t *f, float *positions_xyz,
                                           float *temperatures, uint32_t capacity,
                                           uint32_t *count);

/** Counters of a flame. Grows at the end: set struct_size before the call. */
typedef struct flame_stats {
    uint32_t struct_size; /**< sizeof(flame_stats) as the caller knows it */
    uint32_t particles;   /**< live particles */
    uint32_t vortices;    /**< vortices in the field, random and fixed */
    uint32_t reserved0;   /**< 0 */
    uint64_t steps;       /**< substeps taken since creation or reset */
    uint64_t emitted;     /**< particles born (including dropped ones) */
    uint64_t dropped;     /**< births refused because max_particles were alive */
    double time;          /**< simulated seconds since creation or reset */
    /* ---- 0.2: what the work cost, since creation or reset ---- */
    uint32_t effects;     /**< the enabled effects, FLAME_EFFECT_* bits */
    uint32_t reserved1;   /**< 0 */
    uint64_t force_evaluations;    /**< particle velocity evaluations */
    uint64_t vortex_evaluations;   /**< particle-vortex pairs evaluated */
    uint64_t pair_interactions;    /**< particle pairs of the interaction */
    uint64_t buoyancy_evaluations; /**< particles given buoyancy */
    uint64_t wind_evaluations;     /**< particles given wind */
    uint64_t drift_evaluations;    /**< vortex states moved by the drift */
    uint64_t triangles_drawn;      /**< triangles drawn (all renders), once each a render: after
                                        clipping, those whose pixel bounds meet the image */
    uint64_t pixels_shaded;        /**< pixel (or sample) writes of those triangles (the
                                        pixels of its bounds where a fan is drawn whole) */
    uint64_t tree_nodes_visited;   /**< Barnes-Hut cells looked at */
} flame_stats;

/**
 * Fill the first stats->struct_size bytes of stats (at least up to and
 * including time, 48 bytes in 0.1).
 */
FLAME_API flame_result flame_get_stats(const flame_t *f, flame_stats *stats);

/* ---- Effects ------------------------------------------------------------
 *
 * A flame simulates only the effects it has: the step is assembled from the
 * enabled ones, so a disabled effect costs nothing per particle (its counters
 * in flame_stats stay 0). Disabling an effect gives, bit for bit, the same
 * particles as setting its strength to 0. Bit values are stable.
 */
typedef enum flame_effect {
    FLAME_EFFECT_RANDOM_VORTICES = 1 << 0,  /**< born, growing, declining (vortex.*) */
    FLAME_EFFECT_FIXED_VORTICES = 1 << 1,   /**< the scene's fixed vortices (fixed.speed_scale) */
    FLAME_EFFECT_INTERACTION = 1 << 2,      /**< diffusion between particles (interaction.k) */
    FLAME_EFFECT_BUOYANCY = 1 << 3,         /**< rise by virtual temperature (buoyancy.k) */
    FLAME_EFFECT_WIND = 1 << 4,             /**< constant world-space wind (wind.*) */
    FLAME_EFFECT_VORTEX_DRIFT = 1 << 5,     /**< random vortices carried up (vortex.drift) */
    FLAME_EFFECT_TEMPERATURE_FADE = 1 << 6, /**< the same as temperature.curve = 1 */
    FLAME_EFFECT_ALL = 0x7f,
    FLAME_EFFECT_FORCE32 = 0x7fffffff
} flame_effect;

/** Enable exactly the effects in mask (FLAME_EFFECT_* bits; others refused). */
FLAME_API flame_result flame_set_effects(flame_t *f, uint32_t mask);
/** The enabled effects. */
FLAME_API flame_result flame_get_effects(const flame_t *f, uint32_t *mask);

/**
 * Place the flame in the world: m is a column-major 4x4 affine matrix from the
 * flame's frame to world space (last row 0 0 0 1, invertible, every entry
 * finite and within +-1e9, so that world positions stay floats). The
 * simulation stays in the flame's frame; the matrix applies to rendering, the
 * mesh, flame_get_particles and the default camera, and turns the world-space
 * wind into the flame's frame. NULL restores the identity.
 */
FLAME_API flame_result flame_set_transform(flame_t *f, const float m[16]);

/**
 * A 64-bit hash of everything that decides the flame's future: time,
 * counters, parameters, emitter, vortices and every particle, bit for bit.
 * Equal hashes: the same flame (up to hash collisions); use it to check
 * determinism or that a refused call changed nothing. Stable within one
 * library version and platform, not across them.
 */
FLAME_API flame_result flame_state_hash(const flame_t *f, uint64_t *hash);

/* ---- Threads ------------------------------------------------------------
 *
 * flame_step and the renders split their work into items (particles, image
 * bands) and run them through a task system: by default the flame's own
 * small pool, or the host's job system through two callbacks (the shape of
 * Box2D v3's enqueue/finish). Every item's result is independent of which
 * worker runs it and of how the items are split, so the particles, the state
 * hash and the images are bit for bit the same for any thread count. A flame
 * starts with 1 thread: nothing runs off the caller's thread until asked.
 */

/** Run items [begin, end) on worker `worker` (0 <= worker < worker_count). */
typedef void flame_task_fn(uint32_t begin, uint32_t end, uint32_t worker, void *task_context);

/**
 * The host's enqueue: run task over [0, item_count) in ranges of at least
 * min_range items (the last may be shorter), each exactly once, each with a
 * worker number below the worker_count given to flame_set_task_callbacks and
 * no two ranges at once on the same worker number. Return a handle for
 * finish, or NULL when everything already ran (finish is then not called).
 */
typedef void *flame_enqueue_task_fn(flame_task_fn *task, uint32_t item_count, uint32_t min_range,
                                    void *task_context, void *user_context);
/** The host's finish: return when every range of the enqueued task ran. */
typedef void flame_finish_task_fn(void *user_task, void *user_context);

/**
 * Use the built-in pool with `threads` workers, 1 .. 64 (the calling thread
 * is one of them; 1 runs everything on it). Starts or stops threads; on
 * failure (FLAME_ERR_OUT_OF_MEMORY) the previous setting stays.
 */
FLAME_API flame_result flame_set_threads(flame_t *f, uint32_t threads);

/**
 * Use the host's task system: worker_count worker numbers (1 .. 64), and both
 * callbacks (not NULL). The callbacks are called only from inside flame_step,
 * flame_render_rgba and flame_render_float, on the thread that called them.
 */
FLAME_API flame_result flame_set_task_callbacks(flame_t *f, uint32_t worker_count,
                                                flame_enqueue_task_fn *enqueue,
                                                flame_finish_task_fn *finish, void *user_context);

/** The number of workers in use (the pool's threads or the host's workers). */
FLAME_API flame_result flame_get_threads(const flame_t *f, uint32_t *workers);

/* ---- 0.4 ---- */

/**
 * How long the built-in pool's threads wait for the next job spinning before
 * they sleep, in seconds, 0 .. 1 (a flame starts with 360e-6). A step or a
 * render is several jobs in a row, which meet the threads spinning; a game
 * that steps once a frame meets them asleep, and a thread woken after the
 * machine has idled may join the frame's jobs late or not at all (two threads
 * were then up to a tenth slower than one on light steps of 10^5 particles on
 * the machine of docs/performance.md). A host that can spare the cores may set
 * it above its frame time, so that the threads never sleep between frames:
 * they then keep their cores busy while the flame is idle. Results do not
 * depend on it. Kept across flame_set_threads; a host's job system
 * (flame_set_task_callbacks) has its own. Out of range or not finite:
 * FLAME_ERR_INVALID_ARGUMENT, nothing changed.
 */
FLAME_API flame_result flame_set_thread_spin(flame_t *f, double seconds);

/** The spin of flame_set_thread_spin, in seconds. */
FLAME_API flame_result flame_get_thread_spin(const flame_t *f, double *seconds);

#ifdef __cplusplus
}
#endif

#endif /* FLAME3D_H */
