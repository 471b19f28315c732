/*
 * include/flame3d.h as strict C99: this file is compiled with -std=c99
 * -pedantic-errors -Wall -Wextra -Werror (tests/CMakeLists.txt), so building
 * it is most of the test; header_c99_check() adds run-time checks.
 */
#include "flame3d.h"

#include <stddef.h>

int header_c99_check(void);

/* Compile-time checks without C11's _Static_assert: a negative array size. */
#define FLAME_C99_ASSERT(name, cond) typedef char name[(cond) ? 1 : -1]

FLAME_C99_ASSERT(enum_result_32, sizeof(flame_result) == 4);
FLAME_C99_ASSERT(enum_param_32, sizeof(flame_param) == 4);
FLAME_C99_ASSERT(ok_is_0, FLAME_OK == 0);
FLAME_C99_ASSERT(triangles_is_23, FLAME_PARAM_RENDER_TRIANGLES == 23);
FLAME_C99_ASSERT(stats_time_at_40, offsetof(flame_stats, time) == 40);
FLAME_C99_ASSERT(camera_32_floats, sizeof(flame_camera) == 32 * sizeof(float));
FLAME_C99_ASSERT(vertex_6_floats, sizeof(flame_vertex) == 6 * sizeof(float));
#if defined(__LP64__) || defined(_LP64)
/* 0.1's fields keep their places; 0.2 appended scene_text and the counters,
   0.3 the memory hooks. */
FLAME_C99_ASSERT(config_preset_at_16, offsetof(flame_config, preset) == 16);
FLAME_C99_ASSERT(config_scene_text_at_24, offsetof(flame_config, scene_text) == 24);
FLAME_C99_ASSERT(config_56, sizeof(flame_config) == 56);
FLAME_C99_ASSERT(stats_effects_at_48, offsetof(flame_stats, effects) == 48);
FLAME_C99_ASSERT(stats_128, sizeof(flame_stats) == 128);
#endif

int header_c99_check(void) {
    flame_config cfg;
    flame_stats stats;
    flame_camera cam;
    flame_vertex v;
    flame_t *f = NULL;
    flame_result r = FLAME_OK;
    int32_t p = FLAME_PARAM_RENDER_TRIANGLES;
    /* Every function is declared with a usable type. */
    flame_result (*create)(const flame_config *, flame_t **) = flame_create;
    flame_result (*render)(flame_t *, const flame_camera *, uint8_t *, int32_t, int32_t,
                           int32_t) = flame_render_rgba;
    flame_result (*mesh)(flame_t *, const flame_camera *, flame_vertex *, uint32_t,
                         uint32_t *) = flame_build_mesh;
    (void)stats;
    (void)cam;
    (void)v;
    (void)f;

    flame_config_init(&cfg);
    if (cfg.struct_size != sizeof cfg) return 1;
    if (r != 0 || FLAME_OK != 0) return 2;
    if (p != 23) return 3;
    if (FLAME_ERR_INVALID_ARGUMENT != 1 || FLAME_ERR_INTERNAL != 5) return 4;
    if (FLAME_PARAM_SIM_MAX_SUBSTEP != 0 || FLAME_PARAM_PARTICLE_LIFETIME_JITTER != 24) return 5;
#if defined(__LP64__) || defined(_LP64)
    if (sizeof(flame_config) != 56 || sizeof(flame_stats) != 128) return 6;
#endif
    if (FLAME_VERSION_NUMBER != FLAME_VERSION_MAJOR * 10000 + FLAME_VERSION_MINOR * 100 +
                                    FLAME_VERSION_PATCH)
        return 7;
    if (!create || !render || !mesh) return 8;
    return 0;
}
