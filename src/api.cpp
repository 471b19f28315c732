// The C ABI. The only file that speaks C: it validates every argument, turns
// every exception into a result, and leaves the flame as it was on failure.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <new>
#include <string>

#include "camera.hpp"
#include "flame3d.h"
#include "memory.hpp"
#include "message.hpp"
#include "params.hpp"
#include "presets.hpp"
#include "scene_file.hpp"
#include "render.hpp"
#include "simulation.hpp"
#include "tasks.hpp"

// Made and freed with the hooks (src/memory.hpp), which every block it
// holds records: the flame's own copy of them lives as long as it does.
struct flame {
    flame3d::MemoryHooks hooks;
    flame3d::TaskSystem tasks;  // before the others: they point at it
    flame3d::Simulation sim;
    flame3d::RenderScratch scratch;
    mutable flame3d::String error;

    flame(const flame3d::MemoryHooks &h, const flame3d::Scene &scene, uint64_t seed, uint32_t capacity)
        : hooks(h), sim(scene, seed, capacity), scratch(capacity) {
        sim.set_tasks(tasks);
        scratch.tasks = &tasks;
    }
};

namespace {

using flame3d::strf;

thread_local std::string create_error;

constexpr uint32_t default_capacity = 16384;
constexpr uint32_t max_capacity = 1u << 24;
// Work per flame_step call is bounded: more substeps than this is refused.
constexpr double max_substeps_per_call = 1 << 20;
// flame_config as version 0.1 knows it: the smallest struct_size accepted.
constexpr uint32_t config_size_0_1 = offsetof(flame_config, preset) + sizeof(const char *);
constexpr uint32_t config_size_0_2 = offsetof(flame_config, scene_text) + sizeof(const char *);
constexpr uint32_t stats_size_0_1 = offsetof(flame_stats, time) + sizeof(double);

// The message kept (in the flame's memory); if even that fails, none.
flame_result fail(const flame_t *f, flame_result r, const std::string &msg) {
    try {
        if (f) {
            flame3d::MemoryScope scope(&f->hooks);
            f->error.assign(msg.data(), msg.size());
        } else {
            create_error = msg;
        }
    } catch (...) {
        if (f) f->error.clear(); else create_error.clear();
    }
    return r;
}

// Run body, turning exceptions into results; body returns a flame_result.
template <class Body>
flame_result guarded(const flame_t *f, const char *fn, Body body) {
    // What a call on a flame allocates comes from the flame's hooks.
    flame3d::MemoryScope scope(f ? &f->hooks : nullptr);
    try {
        return body();
    } catch (const std::bad_alloc &) {
        return fail(f, FLAME_ERR_OUT_OF_MEMORY, strf("%s: out of memory", fn));
    } catch (const std::exception &e) {
        return fail(f, FLAME_ERR_INTERNAL, strf("%s: internal error: %s", fn, e.what()));
    } catch (...) {
        return fail(f, FLAME_ERR_INTERNAL, strf("%s: internal error", fn));
    }
}

#define FLAME_REQUIRE(f, cond, ...) \
    do { if (!(cond)) return fail((f), FLAME_ERR_INVALID_ARGUMENT, strf(__VA_ARGS__)); } while (0)

bool valid_param(int32_t p) { return p >= 0 && p < flame3d::param_count; }

std::string image_check(int32_t width, int32_t height) {
    if (width < 1 || width > 65536 || height < 1 || height > 65536)
        return strf("width = %d and height = %d must be in [1, 65536]", width, height);
    if (static_cast<int64_t>(width) * height > (int64_t{1} << 28))
        return strf("width * height = %lld exceeds 2^28 pixels",
                    static_cast<long long>(width) * height);
    return "";
}

}  // namespace

extern "C" {

uint32_t flame_version_number(void) { return FLAME_VERSION_NUMBER; }

const char *flame_version_string(void) {
#define FLAME_STR2(x) #x
#define FLAME_STR(x) FLAME_STR2(x)
    return FLAME_STR(FLAME_VERSION_MAJOR) "." FLAME_STR(FLAME_VERSION_MINOR) "." FLAME_STR(
        FLAME_VERSION_PATCH);
}

const char *flame_result_string(flame_result r) {
    // A C caller may pass any int: read it as one (an enum value out of range is UB in C++).
    int32_t v;
    std::memcpy(&v, &r, sizeof v);
    switch (v) {
    case FLAME_OK: return "ok";
    case FLAME_ERR_INVALID_ARGUMENT: return "invalid argument";
    case FLAME_ERR_OUT_OF_MEMORY: return "out of memory";
    case FLAME_ERR_NOT_FOUND: return "not found";
    case FLAME_ERR_PARSE: return "parse error";
    case FLAME_ERR_INTERNAL: return "internal error";
    default: return "unknown result";
    }
}

const char *flame_last_error(const flame_t *f) { return f ? f->error.c_str() : create_error.c_str(); }

// flame_config grows at the end, and flame_config_init cannot ask its caller
// how large the caller's struct is. So the symbol is versioned (ELF symbol
// versions, src/flame3d.map): a binary built against 0.1 (its reference is
// unversioned, or FLAME_0.1) gets the 0.1 function, which writes the 24 bytes
// of 0.1's struct; binaries built since, and dlsym, get the current one.
namespace {
void config_init(flame_config *cfg, uint32_t size) {
    flame_config c;
    std::memset(&c, 0, sizeof c);
    c.struct_size = size;
    c.max_particles = default_capacity;
    c.seed = 1;
    c.preset = nullptr;
    c.scene_text = nullptr;
    c.mem_alloc = nullptr;
    c.mem_free = nullptr;
    c.mem_user = nullptr;
    std::memcpy(cfg, &c, size);
}
}  // namespace

FLAME_API void flame3d_config_init_0_1(flame_config *cfg) {
    if (cfg) config_init(cfg, config_size_0_1);
}

FLAME_API void flame3d_config_init_0_2(flame_config *cfg) {
    if (cfg) config_init(cfg, config_size_0_2);
}

FLAME_API void flame3d_config_init_0_3(flame_config *cfg) {
    if (cfg) config_init(cfg, sizeof *cfg);
}

__asm__(".symver flame3d_config_init_0_1,flame_config_init@FLAME_0.1");
__asm__(".symver flame3d_config_init_0_2,flame_config_init@FLAME_0.2");
__asm__(".symver flame3d_config_init_0_3,flame_config_init@@FLAME_0.3");

flame_result flame_create(const flame_config *cfg, flame_t **out) {
    return guarded(nullptr, "flame_create", [&]() -> flame_result {
        FLAME_REQUIRE(nullptr, out, "flame_create: out must not be NULL");
        *out = nullptr;
        flame_config c;
        config_init(&c, sizeof c);
        if (cfg) {
            // Only the sizes of released versions: a size between them would
            // cut a field (a pointer) in two.
            FLAME_REQUIRE(nullptr,
                          cfg->struct_size == config_size_0_1 || cfg->struct_size == config_size_0_2 ||
                              cfg->struct_size == sizeof c,
                          "flame_create: cfg->struct_size = %u is not a flame_config size this "
                          "library knows (%u for 0.1, %u for 0.2, %u since 0.3); call "
                          "flame_config_init(&cfg) first",
                          cfg->struct_size, config_size_0_1, config_size_0_2, static_cast<unsigned>(sizeof c));
            // An older caller's smaller struct: the fields it lacks keep their defaults.
            std::memcpy(&c, cfg, cfg->struct_size);
        }
        FLAME_REQUIRE(nullptr, c.max_particles >= 1 && c.max_particles <= max_capacity,
                      "flame_create: cfg->max_particles = %u is out of range [1, %u]",
                      c.max_particles, max_capacity);
        FLAME_REQUIRE(nullptr, (c.mem_alloc == nullptr) == (c.mem_free == nullptr),
                      "flame_create: cfg->mem_alloc and cfg->mem_free must be set both or neither "
                      "(mem_alloc %s, mem_free %s)", c.mem_alloc ? "set" : "NULL", c.mem_free ? "set" : "NULL");
        const flame3d::MemoryHooks hooks{c.mem_alloc, c.mem_free, c.mem_user};
        flame3d::MemoryScope scope(&hooks);
        if (c.scene_text) {
            flame3d::Scene parsed;
            std::string error;
            if (!flame3d::parse_scene(c.scene_text, parsed, error))
                return fail(nullptr, FLAME_ERR_PARSE, "flame_create: cfg->scene_text: " + error);
            *out = flame3d::new_object<flame>(hooks, parsed, c.seed, c.max_particles);
            return FLAME_OK;
        }
        const char *name = c.preset ? c.preset : "candle";
        const flame3d::Scene *scene = flame3d::preset_find(name);
        if (!scene) {
            std::string names;
            for (int i = 0; i < flame3d::preset_count(); ++i)
                names += std::string(i ? ", " : "") + flame3d::preset_name(i);
            return fail(nullptr, FLAME_ERR_NOT_FOUND,
                        strf("flame_create: no preset named \"%.100s\"; presets: %s", name,
                             names.c_str()));
        }
        *out = flame3d::new_object<flame>(hooks, *scene, c.seed, c.max_particles);
        return FLAME_OK;
    });
}

void flame_destroy(flame_t *f) { flame3d::delete_object(f); }

flame_result flame_reset(flame_t *f) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_reset: f must not be NULL");
    return guarded(f, "flame_reset", [&]() -> flame_result {
        f->sim.reset();
        f->scratch.triangles = f->scratch.pixels = 0;
        return FLAME_OK;
    });
}

flame_result flame_step(flame_t *f, double dt) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_step: f must not be NULL");
    return guarded(f, "flame_step", [&]() -> flame_result {
        FLAME_REQUIRE(f, std::isfinite(dt) && dt >= 0.0,
                      "flame_step: dt = %g must be finite and >= 0 seconds", dt);
        const double h = f->sim.max_substep();
        FLAME_REQUIRE(f, dt / h <= max_substeps_per_call,
                      "flame_step: dt = %g s would take %.3g substeps of %g s, more than the "
                      "%.0f allowed in one call; step in parts or raise sim.max_substep",
                      dt, std::ceil(dt / h), h, max_substeps_per_call);
        f->sim.step(dt);
        return FLAME_OK;
    });
}

int32_t flame_preset_count(void) { return flame3d::preset_count(); }

const char *flame_preset_name(int32_t index) { return flame3d::preset_name(index); }

int32_t flame_param_count(void) { return flame3d::param_count; }

flame_result flame_param_find(const char *name, int32_t *param) {
    if (!name || !param)
        return fail(nullptr, FLAME_ERR_INVALID_ARGUMENT,
                    "flame_param_find: name and param must not be NULL");
    const int id = flame3d::param_find(name);
    if (id < 0)
        return fail(nullptr, FLAME_ERR_NOT_FOUND,
                    strf("flame_param_find: no parameter named \"%.100s\"", name));
    *param = id;
    return FLAME_OK;
}

flame_result flame_param_info(int32_t param, const char **name, double *min_value,
                              double *max_value, double *default_value) {
    if (!valid_param(param))
        return fail(nullptr, FLAME_ERR_INVALID_ARGUMENT,
                    strf("flame_param_info: param = %d is not a parameter id [0, %d)", param,
                         flame3d::param_count));
    const flame3d::ParamInfo &i = flame3d::param_info(param);
    if (name) *name = i.name;
    if (min_value) *min_value = i.min_value;
    if (max_value) *max_value = i.max_value;
    if (default_value) *default_value = i.default_value;
    return FLAME_OK;
}

flame_result flame_set_param(flame_t *f, int32_t param, double value) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_set_param: f must not be NULL");
    return guarded(f, "flame_set_param", [&]() -> flame_result {
        FLAME_REQUIRE(f, valid_param(param),
                      "flame_set_param: param = %d is not a parameter id [0, %d)", param,
                      flame3d::param_count);
        const std::string bad = flame3d::param_check(f->sim.scene().params, param, value);
        FLAME_REQUIRE(f, bad.empty(), "flame_set_param: %s", bad.c_str());
        f->sim.set_param(param, value);
        return FLAME_OK;
    });
}

flame_result flame_get_param(const flame_t *f, int32_t param, double *value) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_get_param: f must not be NULL");
    FLAME_REQUIRE(f, valid_param(param), "flame_get_param: param = %d is not a parameter id [0, %d)",
                  param, flame3d::param_count);
    FLAME_REQUIRE(f, value, "flame_get_param: value must not be NULL");
    *value = f->sim.scene().params.v[param];
    return FLAME_OK;
}

flame_result flame_camera_look_at(flame_camera *cam, const float eye[3], const float target[3],
                                  const float up[3], float fov_y_degrees, float aspect,
                                  float z_near, float z_far) {
    if (!cam || !eye || !target || !up)
        return fail(nullptr, FLAME_ERR_INVALID_ARGUMENT,
                    "flame_camera_look_at: cam, eye, target and up must not be NULL");
    const std::string bad = flame3d::camera_look_at(
        *cam, {eye[0], eye[1], eye[2]}, {target[0], target[1], target[2]}, {up[0], up[1], up[2]},
        fov_y_degrees, aspect, z_near, z_far);
    if (!bad.empty())
        return fail(nullptr, FLAME_ERR_INVALID_ARGUMENT, "flame_camera_look_at: " + bad);
    return FLAME_OK;
}

flame_result flame_default_camera(const flame_t *f, float aspect, flame_camera *cam) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_default_camera: f must not be NULL");
    FLAME_REQUIRE(f, cam, "flame_default_camera: cam must not be NULL");
    FLAME_REQUIRE(f, std::isfinite(aspect) && aspect > 0.0f,
                  "flame_default_camera: aspect = %g must be finite and > 0", aspect);
    // The scene's camera is in the flame's frame: it follows the transform.
    const flame3d::CameraSpec &c = f->sim.scene().camera;
    const std::string bad = flame3d::camera_look_at(
        *cam, f->sim.to_world(c.eye), f->sim.to_world(c.target), f->sim.direction_to_world(c.up),
        c.fov_y_degrees, aspect, c.z_near, c.z_far);
    FLAME_REQUIRE(f, bad.empty(), "flame_default_camera: %s", bad.c_str());
    return FLAME_OK;
}

flame_result flame_render_rgba(flame_t *f, const flame_camera *cam, uint8_t *rgba, int32_t width,
                               int32_t height, int32_t stride_bytes) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_render_rgba: f must not be NULL");
    return guarded(f, "flame_render_rgba", [&]() -> flame_result {
        FLAME_REQUIRE(f, cam && rgba, "flame_render_rgba: cam and rgba must not be NULL");
        const std::string bad_cam = flame3d::camera_check(*cam);
        FLAME_REQUIRE(f, bad_cam.empty(), "flame_render_rgba: %s", bad_cam.c_str());
        const std::string bad = image_check(width, height);
        FLAME_REQUIRE(f, bad.empty(), "flame_render_rgba: %s", bad.c_str());
        FLAME_REQUIRE(f, static_cast<int64_t>(stride_bytes) >= int64_t{4} * width,
                      "flame_render_rgba: stride_bytes = %d must be >= 4 * width = %lld",
                      stride_bytes, static_cast<long long>(width) * 4);
        flame3d::render_rgba(f->sim, *cam, rgba, width, height, stride_bytes, f->scratch);
        return FLAME_OK;
    });
}

flame_result flame_render_float(flame_t *f, const flame_camera *cam, float *rgba, int32_t width,
                                int32_t height, int32_t stride_bytes) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_render_float: f must not be NULL");
    return guarded(f, "flame_render_float", [&]() -> flame_result {
        FLAME_REQUIRE(f, cam && rgba, "flame_render_float: cam and rgba must not be NULL");
        FLAME_REQUIRE(f, reinterpret_cast<uintptr_t>(rgba) % alignof(float) == 0,
                      "flame_render_float: rgba must be aligned for float");
        const std::string bad_cam = flame3d::camera_check(*cam);
        FLAME_REQUIRE(f, bad_cam.empty(), "flame_render_float: %s", bad_cam.c_str());
        const std::string bad = image_check(width, height);
        FLAME_REQUIRE(f, bad.empty(), "flame_render_float: %s", bad.c_str());
        FLAME_REQUIRE(f, static_cast<int64_t>(stride_bytes) >= int64_t{16} * width && stride_bytes % 4 == 0,
                      "flame_render_float: stride_bytes = %d must be >= 16 * width = %lld and a "
                      "multiple of 4", stride_bytes, static_cast<long long>(width) * 16);
        flame3d::render_float(f->sim, *cam, rgba, width, height, stride_bytes, f->scratch);
        return FLAME_OK;
    });
}

flame_result flame_build_mesh(flame_t *f, const flame_camera *cam, flame_vertex *vertices,
                              uint32_t capacity, uint32_t *count) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_build_mesh: f must not be NULL");
    return guarded(f, "flame_build_mesh", [&]() -> flame_result {
        FLAME_REQUIRE(f, cam && count, "flame_build_mesh: cam and count must not be NULL");
        const std::string bad_cam = flame3d::camera_check(*cam);
        FLAME_REQUIRE(f, bad_cam.empty(), "flame_build_mesh: %s", bad_cam.c_str());
        const uint64_t need = flame3d::build_mesh(f->sim, *cam, vertices, capacity, f->scratch);
        FLAME_REQUIRE(f, need <= UINT32_MAX,
                      "flame_build_mesh: the mesh has %llu vertices, more than a uint32_t counts; "
                      "lower render.triangles", static_cast<unsigned long long>(need));
        *count = static_cast<uint32_t>(need);
        FLAME_REQUIRE(f, !vertices || need <= capacity,
                      "flame_build_mesh: capacity = %u vertices is too small; the mesh needs %llu",
                      capacity, static_cast<unsigned long long>(need));
        return FLAME_OK;
    });
}

uint32_t flame_particle_count(const flame_t *f) { return f ? f->sim.particles().count : 0; }

flame_result flame_get_particles(const flame_t *f, float *positions_xyz, float *temperatures,
                                 uint32_t capacity, uint32_t *count) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_get_particles: f must not be NULL");
    FLAME_REQUIRE(f, count, "flame_get_particles: count must not be NULL");
    const flame3d::ParticleStore &s = f->sim.particles();
    *count = s.count;
    FLAME_REQUIRE(f, (!positions_xyz && !temperatures) || capacity >= s.count,
                  "flame_get_particles: capacity = %u particles is too small; %u are alive",
                  capacity, s.count);
    for (uint32_t i = 0; i < s.count; ++i) {
        if (positions_xyz) {
            const flame3d::Vec3 w = f->sim.to_world({s.x[i], s.y[i], s.z[i]});
            positions_xyz[3 * i + 0] = static_cast<float>(w.x);
            positions_xyz[3 * i + 1] = static_cast<float>(w.y);
            positions_xyz[3 * i + 2] = static_cast<float>(w.z);
        }
        if (temperatures) temperatures[i] = static_cast<float>(f->sim.temperature_of(i));
    }
    return FLAME_OK;
}

flame_result flame_get_stats(const flame_t *f, flame_stats *stats) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_get_stats: f must not be NULL");
    FLAME_REQUIRE(f, stats, "flame_get_stats: stats must not be NULL");
    FLAME_REQUIRE(f, stats->struct_size >= stats_size_0_1 && stats->struct_size <= sizeof(flame_stats),
                  "flame_get_stats: stats->struct_size = %u must be in [%u, %u]; set it to "
                  "sizeof(flame_stats)", stats->struct_size, stats_size_0_1,
                  static_cast<unsigned>(sizeof(flame_stats)));
    flame_stats s;
    std::memset(&s, 0, sizeof s);
    s.struct_size = stats->struct_size;
    s.particles = f->sim.particles().count;
    s.vortices = f->sim.field().size();
    s.steps = f->sim.substeps();
    s.emitted = f->sim.emitted();
    s.dropped = f->sim.dropped();
    s.time = f->sim.time();
    const flame3d::Counters &c = f->sim.counters();
    s.effects = f->sim.effects();
    s.force_evaluations = c.force;
    s.vortex_evaluations = c.vortex;
    s.pair_interactions = c.pairs;
    s.buoyancy_evaluations = c.buoyancy;
    s.wind_evaluations = c.wind;
    s.drift_evaluations = c.drift;
    s.triangles_drawn = f->scratch.triangles;
    s.pixels_shaded = f->scratch.pixels;
    s.tree_nodes_visited = c.nodes;
    std::memcpy(stats, &s, stats->struct_size);
    return FLAME_OK;
}

flame_result flame_set_effects(flame_t *f, uint32_t mask) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_set_effects: f must not be NULL");
    FLAME_REQUIRE(f, (mask & ~uint32_t{FLAME_EFFECT_ALL}) == 0,
                  "flame_set_effects: mask = 0x%x has bits outside FLAME_EFFECT_ALL = 0x%x",
                  mask, static_cast<unsigned>(FLAME_EFFECT_ALL));
    f->sim.set_effects(mask);
    return FLAME_OK;
}

flame_result flame_get_effects(const flame_t *f, uint32_t *mask) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_get_effects: f must not be NULL");
    FLAME_REQUIRE(f, mask, "flame_get_effects: mask must not be NULL");
    *mask = f->sim.effects();
    return FLAME_OK;
}

flame_result flame_set_transform(flame_t *f, const float m[16]) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_set_transform: f must not be NULL");
    if (!m) {
        f->sim.set_transform(nullptr, nullptr);
        return FLAME_OK;
    }
    for (int i = 0; i < 16; ++i)
        FLAME_REQUIRE(f, std::isfinite(m[i]), "flame_set_transform: m[%d] = %g is not finite", i,
                      static_cast<double>(m[i]));
    // Scene points are within 1e9 too (scene_file.cpp): world positions then
    // stay far inside float's range (flame_get_particles, the mesh).
    for (int i = 0; i < 16; ++i)
        FLAME_REQUIRE(f, std::fabs(m[i]) <= 1e9f,
                      "flame_set_transform: m[%d] = %g is out of range; expected |m[i]| <= 1e9 "
                      "(world positions are floats)", i, static_cast<double>(m[i]));
    FLAME_REQUIRE(f, m[3] == 0.0f && m[7] == 0.0f && m[11] == 0.0f && m[15] == 1.0f,
                  "flame_set_transform: m must be affine: its last row (m[3], m[7], m[11], "
                  "m[15]) must be 0 0 0 1, got %g %g %g %g", static_cast<double>(m[3]),
                  static_cast<double>(m[7]), static_cast<double>(m[11]), static_cast<double>(m[15]));
    // The inverse of the linear part (row-major), for the world-space wind.
    auto a = [m](int row, int col) { return static_cast<double>(m[col * 4 + row]); };
    const double c00 = a(1, 1) * a(2, 2) - a(1, 2) * a(2, 1), c01 = a(1, 2) * a(2, 0) - a(1, 0) * a(2, 2),
                 c02 = a(1, 0) * a(2, 1) - a(1, 1) * a(2, 0);
    const double det = a(0, 0) * c00 + a(0, 1) * c01 + a(0, 2) * c02;
    double scale = 0;
    for (int i = 0; i < 12; ++i) scale = std::max(scale, std::fabs(static_cast<double>(m[i])));
    FLAME_REQUIRE(f, std::fabs(det) > 1e-12 * scale * scale * scale && std::isfinite(1.0 / det),
                  "flame_set_transform: m's linear part is singular (determinant %g)", det);
    const double inv[9] = {c00 / det, (a(0, 2) * a(2, 1) - a(0, 1) * a(2, 2)) / det,
                           (a(0, 1) * a(1, 2) - a(0, 2) * a(1, 1)) / det,
                           c01 / det, (a(0, 0) * a(2, 2) - a(0, 2) * a(2, 0)) / det,
                           (a(0, 2) * a(1, 0) - a(0, 0) * a(1, 2)) / det,
                           c02 / det, (a(0, 1) * a(2, 0) - a(0, 0) * a(2, 1)) / det,
                           (a(0, 0) * a(1, 1) - a(0, 1) * a(1, 0)) / det};
    for (double v : inv)
        FLAME_REQUIRE(f, std::isfinite(v), "flame_set_transform: m's inverse is not finite");
    f->sim.set_transform(m, inv);
    return FLAME_OK;
}

flame_result flame_state_hash(const flame_t *f, uint64_t *hash) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_state_hash: f must not be NULL");
    FLAME_REQUIRE(f, hash, "flame_state_hash: hash must not be NULL");
    *hash = f->sim.state_hash();
    return FLAME_OK;
}

}  // extern "C"

flame_result flame_set_threads(flame_t *f, uint32_t threads) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_set_threads: f must not be NULL");
    FLAME_REQUIRE(f, threads >= 1 && threads <= flame3d::TaskSystem::max_workers,
                  "flame_set_threads: threads = %u must be 1 .. %u", threads,
                  flame3d::TaskSystem::max_workers);
    return guarded(f, "flame_set_threads", [&]() -> flame_result {
        // Scratch for the workers first (it only grows), then the pool, which
        // keeps the old one if it cannot start.
        f->scratch.reserve_workers(threads);
        f->sim.reserve_workers(threads);
        f->tasks.use_pool(threads);
        return FLAME_OK;
    });
}

flame_result flame_set_task_callbacks(flame_t *f, uint32_t worker_count,
                                      flame_enqueue_task_fn *enqueue, flame_finish_task_fn *finish,
                                      void *user_context) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_set_task_callbacks: f must not be NULL");
    FLAME_REQUIRE(f, worker_count >= 1 && worker_count <= flame3d::TaskSystem::max_workers,
                  "flame_set_task_callbacks: worker_count = %u must be 1 .. %u", worker_count,
                  flame3d::TaskSystem::max_workers);
    FLAME_REQUIRE(f, enqueue && finish,
                  "flame_set_task_callbacks: enqueue and finish must not be NULL");
    return guarded(f, "flame_set_task_callbacks", [&]() -> flame_result {
        f->scratch.reserve_workers(worker_count);
        f->sim.reserve_workers(worker_count);
        f->tasks.use_host(worker_count, enqueue, finish, user_context);
        return FLAME_OK;
    });
}

flame_result flame_get_threads(const flame_t *f, uint32_t *workers) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_get_threads: f must not be NULL");
    FLAME_REQUIRE(f, workers, "flame_get_threads: workers must not be NULL");
    *workers = f->tasks.workers();
    return FLAME_OK;
}

flame_result flame_set_thread_spin(flame_t *f, double seconds) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_set_thread_spin: f must not be NULL");
    FLAME_REQUIRE(f, seconds >= 0.0 && seconds <= flame3d::TaskSystem::max_spin,
                  "flame_set_thread_spin: seconds = %g must be 0 .. %g", seconds,
                  flame3d::TaskSystem::max_spin);
    f->tasks.set_spin(seconds);
    return FLAME_OK;
}

flame_result flame_get_thread_spin(const flame_t *f, double *seconds) {
    if (!f) return fail(f, FLAME_ERR_INVALID_ARGUMENT, "flame_get_thread_spin: f must not be NULL");
    FLAME_REQUIRE(f, seconds, "flame_get_thread_spin: seconds must not be NULL");
    *seconds = f->tasks.spin();
    return FLAME_OK;
}
