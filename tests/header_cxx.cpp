// include/flame3d.h as strict C++11: this file is compiled with -std=c++11
// -pedantic-errors -Wall -Wextra -Werror (tests/CMakeLists.txt). Linking it
// into test_header also checks that the declarations have C linkage.
#include "flame3d.h"

#include <cstddef>
#include <type_traits>

extern "C" int header_cxx_check(void);

static_assert(sizeof(flame_result) == 4, "flame_result is 32 bits");
static_assert(sizeof(flame_param) == 4, "flame_param is 32 bits");
static_assert(FLAME_OK == 0, "FLAME_OK is 0");
static_assert(FLAME_PARAM_RENDER_TRIANGLES == 23, "render.triangles is id 23");
static_assert(std::is_standard_layout<flame_config>::value, "flame_config is C layout");
static_assert(std::is_standard_layout<flame_stats>::value, "flame_stats is C layout");
static_assert(offsetof(flame_stats, time) == 40, "flame_stats.time at 40");
#if defined(__LP64__) || defined(_LP64)
static_assert(offsetof(flame_config, preset) == 16, "0.1's flame_config prefix is kept");
static_assert(offsetof(flame_config, scene_text) == 24, "0.2's flame_config prefix is kept");
static_assert(sizeof(flame_config) == 56, "flame_config is 56 bytes on LP64 since 0.3");
static_assert(offsetof(flame_stats, effects) == 48, "0.1's flame_stats prefix is kept");
static_assert(sizeof(flame_stats) == 128, "flame_stats is 128 bytes on LP64 since 0.2");
#endif

extern "C" int header_cxx_check(void) {
    flame_config cfg;
    flame_config_init(&cfg);
    if (cfg.struct_size != sizeof cfg) return 1;
    if (cfg.preset != nullptr) return 2;
    const flame_result r = FLAME_OK;
    if (r != 0) return 3;
    const int32_t p = FLAME_PARAM_RENDER_TRIANGLES;
    if (p != 23) return 4;
    // The declarations have the documented types.
    flame_result (*create)(const flame_config *, flame_t **) = flame_create;
    void (*destroy)(flame_t *) = flame_destroy;
    const char *(*last_error)(const flame_t *) = flame_last_error;
    if (!create || !destroy || !last_error) return 5;
    if (flame_version_number() != static_cast<uint32_t>(FLAME_VERSION_NUMBER)) return 6;
    return 0;
}
