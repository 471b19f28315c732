// libFuzzer target: the scene text (TOML), the one text the library parses
// (flame_config.scene_text, docs/scenes.md), fed to flame_create as it is.
//
// What must hold, whatever the bytes (each failure is __builtin_trap()):
//   - no crash, no sanitizer report, no hang (the input's length is the
//     fuzzer's -max_len; a scene that parses is stepped and rendered only as
//     far as a small work budget allows);
//   - a refused scene: FLAME_ERR_PARSE (or INVALID_ARGUMENT / NOT_FOUND for
//     a bad value or name, OUT_OF_MEMORY), never FLAME_ERR_INTERNAL; *out set
//     to NULL; a message; for a parse error, a message giving the line;
//   - an accepted scene: every parameter within its bounds, the flame steps
//     with finite positions and temperatures, renders and builds its mesh,
//     and the same text gives the same flame (state hash) twice.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "flame3d.h"

#define CHECK(cond)                          \
    do {                                     \
        if (!(cond)) __builtin_trap();       \
    } while (0)

namespace {

double param(const flame_t *f, int32_t p) {
    double v = 0;
    CHECK(flame_get_param(f, p, &v) == FLAME_OK);
    return v;
}

uint64_t run(const std::string &text) {
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.max_particles = 64;
    cfg.seed = 5;
    cfg.scene_text = text.c_str();
    flame_t *f = reinterpret_cast<flame_t *>(&cfg);
    const flame_result r = flame_create(&cfg, &f);
    if (r != FLAME_OK) {
        CHECK(f == nullptr);
        CHECK(r == FLAME_ERR_PARSE || r == FLAME_ERR_INVALID_ARGUMENT || r == FLAME_ERR_NOT_FOUND ||
              r == FLAME_ERR_OUT_OF_MEMORY);
        const char *msg = flame_last_error(nullptr);
        CHECK(msg && msg[0] != '\0');
        if (r == FLAME_ERR_PARSE) CHECK(std::strstr(msg, "line") != nullptr);
        return 0;
    }
    CHECK(f != nullptr);
    for (int32_t p = 0; p < flame_param_count(); ++p) {
        double lo, hi;
        CHECK(flame_param_info(p, nullptr, &lo, &hi, nullptr) == FLAME_OK);
        const double v = param(f, p);
        CHECK(std::isfinite(v) && v >= lo && v <= hi);
    }
    flame_stats s;
    std::memset(&s, 0, sizeof s);
    s.struct_size = sizeof s;
    CHECK(flame_get_stats(f, &s) == FLAME_OK);
    // A small step: at most as many substeps as a budget of pair and vortex
    // visits allows (the library's substep is at least h_min).
    const double h_min = std::min(param(f, FLAME_PARAM_SIM_MAX_SUBSTEP),
                                  param(f, FLAME_PARAM_VORTEX_LIFETIME_MIN));
    const double per = 64.0 * (64 + s.vortices) + s.vortices + 64;
    const double substeps = std::min(8.0, std::floor(4e5 / per));
    if (substeps >= 1) {
        CHECK(flame_step(f, h_min * substeps) == FLAME_OK);
        const uint32_t n = flame_particle_count(f);
        std::vector<float> pos(3 * 64 + 3), temp(64 + 1);
        uint32_t m = 0;
        CHECK(flame_get_particles(f, pos.data(), temp.data(), 64, &m) == FLAME_OK && m == n);
        for (uint32_t i = 0; i < 3 * n; ++i) CHECK(std::isfinite(pos[i]));
        for (uint32_t i = 0; i < n; ++i) CHECK(std::isfinite(temp[i]) && temp[i] >= 0.0f);
    }
    flame_camera cam;
    if (flame_default_camera(f, 1.0f, &cam) == FLAME_OK) {
        uint8_t img[8 * 8 * 4];
        CHECK(flame_render_rgba(f, &cam, img, 8, 8, 32) == FLAME_OK);
        uint32_t nv = 0;
        CHECK(flame_build_mesh(f, &cam, nullptr, 0, &nv) == FLAME_OK);
    } else {
        CHECK(flame_last_error(f)[0] != '\0');
    }
    uint64_t h = 0;
    CHECK(flame_state_hash(f, &h) == FLAME_OK);
    flame_destroy(f);
    return h;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    // The text ends at the first NUL, as a C string does.
    const std::string text(reinterpret_cast<const char *>(data), strnlen(reinterpret_cast<const char *>(data), size));
    const uint64_t a = run(text);
    CHECK(run(text) == a);
    return 0;
}
