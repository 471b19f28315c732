/*
 * flame3d.hpp: an optional, header-only C++17 wrapper over flame3d.h.
 *
 * The library's ABI stays the C one: this header only adds, on the caller's
 * side, RAII ownership of the handle (flame3d::Flame, move-only), exceptions
 * for failed calls (flame3d::Error, carrying the flame_result and the
 * library's message) and std::vector / pointer-plus-size overloads for the
 * output buffers. Nothing here is compiled into libflame3d; it links against
 * the same C symbols as a C program does.
 *
 *     #include <flame3d.hpp>
 *     flame3d::Flame f("candle", 7);
 *     f.set_param("buoyancy.k", 2.0);          // throws flame3d::Error if refused
 *     flame_camera cam = f.default_camera(1.0f);
 *     std::vector<std::uint8_t> rgba;
 *     for (int i = 0; i < 240; ++i) {
 *         f.step(1.0 / 24);
 *         f.render(cam, rgba, 512, 512);       // resized to 512 * 512 * 4
 *     }
 *
 * Threads: as for the C API, one Flame from one thread at a time; different
 * Flames from different threads at once.
 *
 * A moved-from Flame is empty: operator bool is false, destroying or
 * assigning to it is fine, particle_count() is 0 and every other call throws
 * flame3d::Error (FLAME_ERR_INVALID_ARGUMENT) rather than touching NULL.
 */
#ifndef FLAME3D_HPP
#define FLAME3D_HPP

#include "flame3d.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace flame3d {

/** A failed call: the flame_result and the library's message. */
class Error : public std::runtime_error {
public:
    Error(flame_result code, const std::string &message)
        : std::runtime_error(message.empty() ? std::string(flame_result_string(code)) : message),
          code_(code) {}

    /** The flame_result of the failed call (never FLAME_OK). */
    flame_result code() const noexcept { return code_; }
    /** A static English name for code(), e.g. "invalid argument". */
    const char *code_string() const noexcept { return flame_result_string(code_); }

private:
    flame_result code_;
};

namespace detail {

/* Throw for a failed call. The message is read at once: flame_last_error()
   stays valid only until the next call on the same handle. */
inline void check(flame_result r, const flame_t *f) {
    if (r != FLAME_OK) {
        const char *msg = flame_last_error(f);
        throw Error(r, msg ? std::string(msg) : std::string());
    }
}

}  // namespace detail

/** The runtime library's version, "MAJOR.MINOR.PATCH". */
inline std::string version_string() { return flame_version_string(); }
/** The runtime library's version as FLAME_VERSION_NUMBER. */
inline std::uint32_t version_number() noexcept { return flame_version_number(); }

/** The names of the built-in presets ("candle", "bonfire", ...). */
inline std::vector<std::string> presets() {
    std::vector<std::string> names;
    const std::int32_t n = flame_preset_count();
    for (std::int32_t i = 0; i < n; ++i)
        if (const char *name = flame_preset_name(i)) names.emplace_back(name);
    return names;
}

/** Number of parameters; ids are 0 .. param_count() - 1. */
inline std::int32_t param_count() noexcept { return flame_param_count(); }

/** The id of the parameter called name; Error FLAME_ERR_NOT_FOUND if none. */
inline std::int32_t param_id(const std::string &name) {
    std::int32_t id = -1;
    detail::check(flame_param_find(name.c_str(), &id), nullptr);
    return id;
}

/** A parameter's stable name, bounds and (candle preset's) default. */
struct ParamInfo {
    std::int32_t id;
    std::string name;
    double min_value;
    double max_value;
    double default_value;
};

/** Name, bounds and default of parameter id; Error for an unknown id. */
inline ParamInfo param_info(std::int32_t id) {
    const char *name = nullptr;
    ParamInfo info{id, std::string(), 0.0, 0.0, 0.0};
    detail::check(
        flame_param_info(id, &name, &info.min_value, &info.max_value, &info.default_value),
        nullptr);
    info.name = name ? name : "";
    return info;
}
/** As param_info(id), by name. */
inline ParamInfo param_info(const std::string &name) { return param_info(param_id(name)); }

using Vec3 = std::array<float, 3>;

/**
 * A camera as gluLookAt(eye, target, up) and gluPerspective(fov_y_degrees,
 * aspect, z_near, z_far); Error with the library's message for values it
 * refuses (see flame_camera_look_at).
 */
inline flame_camera look_at(const Vec3 &eye, const Vec3 &target, const Vec3 &up,
                            float fov_y_degrees, float aspect, float z_near, float z_far) {
    flame_camera cam{};
    detail::check(flame_camera_look_at(&cam, eye.data(), target.data(), up.data(),
                                       fov_y_degrees, aspect, z_near, z_far),
                  nullptr);
    return cam;
}

/** A config filled by flame_config_init(): the defaults, struct_size set. */
inline flame_config default_config() noexcept {
    flame_config cfg;
    flame_config_init(&cfg);
    return cfg;
}

/** The live particles: 3 floats (x, y, z) and one temperature each. */
struct Particles {
    std::vector<float> positions_xyz;
    std::vector<float> temperatures;
    std::size_t size() const noexcept { return temperatures.size(); }
};

/** An owned flame_t: created in the constructor, destroyed in the destructor. */
class Flame {
public:
    /** Create from a full config (fill it with default_config() first). */
    explicit Flame(const flame_config &cfg) { create(&cfg); }

    /** Create a built-in preset ("candle", "bonfire") with a seed. */
    explicit Flame(const std::string &preset = "candle", std::uint64_t seed = 1) {
        flame_config cfg = default_config();
        cfg.preset = preset.c_str();
        cfg.seed = seed;
        create(&cfg);
    }

    /** Create from a scene in TOML (docs/scenes.md); Error FLAME_ERR_PARSE
        with the line and column of a bad scene. */
    static Flame from_scene(const std::string &scene_text, std::uint64_t seed = 1) {
        flame_config cfg = default_config();
        cfg.scene_text = scene_text.c_str();
        cfg.seed = seed;
        return Flame(cfg);
    }

    /** Take ownership of a flame made with flame_create() (may be NULL). */
    static Flame adopt(flame_t *f) noexcept { return Flame(f); }

    ~Flame() { flame_destroy(f_); }

    Flame(const Flame &) = delete;
    Flame &operator=(const Flame &) = delete;
    Flame(Flame &&other) noexcept : f_(std::exchange(other.f_, nullptr)) {}
    Flame &operator=(Flame &&other) noexcept {
        if (this != &other) {
            flame_destroy(f_);
            f_ = std::exchange(other.f_, nullptr);
        }
        return *this;
    }

    /** The C handle, for calls this wrapper lacks; NULL when empty. */
    flame_t *get() const noexcept { return f_; }
    /** Give up ownership: the caller must flame_destroy() the result. */
    flame_t *release() noexcept { return std::exchange(f_, nullptr); }
    /** False for a moved-from or released Flame. */
    explicit operator bool() const noexcept { return f_ != nullptr; }

    /** Advance by dt >= 0 seconds (see flame_step). */
    void step(double dt) { check(flame_step(live(), dt)); }
    /** Back to t = 0 with the same seed and current parameters. */
    void reset() { check(flame_reset(live())); }

    /** Set parameter id (FLAME_PARAM_*); Error, old value kept, if refused. */
    void set_param(std::int32_t id, double value) { check(flame_set_param(live(), id, value)); }
    /** Set a parameter by name, e.g. "buoyancy.k". */
    void set_param(const std::string &name, double value) {
        live();
        set_param(param_id(name), value);
    }
    /** A parameter's current value. */
    double get_param(std::int32_t id) const {
        double v = 0.0;
        check(flame_get_param(live(), id, &v));
        return v;
    }
    /** A parameter's current value, by name. */
    double get_param(const std::string &name) const {
        live();
        return get_param(param_id(name));
    }

    /** Enable exactly the effects in mask (FLAME_EFFECT_* bits). */
    void set_effects(std::uint32_t mask) { check(flame_set_effects(live(), mask)); }
    /** The enabled effects. */
    std::uint32_t get_effects() const {
        std::uint32_t mask = 0;
        check(flame_get_effects(live(), &mask));
        return mask;
    }

    /** Run the step and the renders on the built-in pool with `threads`
        workers, 1 .. 64 (flame_set_threads); results do not depend on it. */
    void set_threads(std::uint32_t threads) { check(flame_set_threads(live(), threads)); }
    /** Seconds the pool's threads spin for the next job before they sleep,
        0 .. 1 (flame_set_thread_spin); results do not depend on it. */
    void set_thread_spin(double seconds) { check(flame_set_thread_spin(live(), seconds)); }
    double thread_spin() const {
        double v = 0.0;
        check(flame_get_thread_spin(live(), &v));
        return v;
    }
    /** Run them on the host's job system (flame_set_task_callbacks). */
    void set_task_callbacks(std::uint32_t worker_count, flame_enqueue_task_fn *enqueue,
                            flame_finish_task_fn *finish, void *user_context) {
        check(flame_set_task_callbacks(live(), worker_count, enqueue, finish, user_context));
    }
    /** The workers in use (flame_get_threads). */
    std::uint32_t threads() const {
        std::uint32_t n = 0;
        check(flame_get_threads(live(), &n));
        return n;
    }

    /** Place the flame in the world: a column-major affine 4x4 matrix from
        the flame's frame to world space (see flame_set_transform). */
    void set_transform(const std::array<float, 16> &m) {
        check(flame_set_transform(live(), m.data()));
    }
    /** Back to the identity transform. */
    void clear_transform() { check(flame_set_transform(live(), nullptr)); }

    /** The preset's camera framing the flame, for width / height = aspect. */
    flame_camera default_camera(float aspect = 1.0f) const {
        flame_camera cam{};
        check(flame_default_camera(live(), aspect, &cam));
        return cam;
    }

    /**
     * Render into the caller's buffer of size_bytes bytes: width x height RGBA8
     * pixels, top row first, rows stride_bytes apart (see flame_render_rgba).
     * A buffer shorter than stride_bytes * (height - 1) + 4 * width is refused
     * with Error before the library is called.
     */
    void render(const flame_camera &cam, std::uint8_t *rgba, std::size_t size_bytes,
                std::int32_t width, std::int32_t height, std::int32_t stride_bytes) {
        flame_t *f = live();
        if (width > 0 && height > 0 && stride_bytes > 0) {
            const std::size_t need = static_cast<std::size_t>(stride_bytes) *
                                         static_cast<std::size_t>(height - 1) +
                                     4u * static_cast<std::size_t>(width);
            if (size_bytes < need)
                throw Error(FLAME_ERR_INVALID_ARGUMENT,
                            "flame3d::Flame::render: the buffer has " +
                                std::to_string(size_bytes) + " bytes; " +
                                std::to_string(width) + " x " + std::to_string(height) +
                                " pixels with a stride of " + std::to_string(stride_bytes) +
                                " bytes need " + std::to_string(need));
        }
        check(flame_render_rgba(f, &cam, rgba, width, height, stride_bytes));
    }
    /** Render into rgba, resized to width * height * 4 (stride 4 * width). */
    void render(const flame_camera &cam, std::vector<std::uint8_t> &rgba, std::int32_t width,
                std::int32_t height) {
        live();
        check_image_size("render", width, height);
        const std::size_t stride = 4u * static_cast<std::size_t>(width);
        rgba.resize(stride * static_cast<std::size_t>(height));
        render(cam, rgba.data(), rgba.size(), width, height, static_cast<std::int32_t>(stride));
    }
    /** Render into a new width * height * 4 vector. */
    std::vector<std::uint8_t> render(const flame_camera &cam, std::int32_t width,
                                     std::int32_t height) {
        std::vector<std::uint8_t> rgba;
        render(cam, rgba, width, height);
        return rgba;
    }

    /**
     * The image before its 8-bit conversion (see flame_render_float): 4 floats
     * a pixel, unclamped linear R, G, B and A = max(R, G, B), top row first,
     * rows stride_bytes apart, into the caller's buffer of size_bytes bytes
     * (checked first, as for render()).
     */
    void render_float(const flame_camera &cam, float *rgba, std::size_t size_bytes,
                      std::int32_t width, std::int32_t height, std::int32_t stride_bytes) {
        flame_t *f = live();
        if (width > 0 && height > 0 && stride_bytes > 0) {
            const std::size_t need = static_cast<std::size_t>(stride_bytes) *
                                         static_cast<std::size_t>(height - 1) +
                                     16u * static_cast<std::size_t>(width);
            if (size_bytes < need)
                throw Error(FLAME_ERR_INVALID_ARGUMENT,
                            "flame3d::Flame::render_float: the buffer has " +
                                std::to_string(size_bytes) + " bytes; " +
                                std::to_string(width) + " x " + std::to_string(height) +
                                " pixels with a stride of " + std::to_string(stride_bytes) +
                                " bytes need " + std::to_string(need));
        }
        check(flame_render_float(f, &cam, rgba, width, height, stride_bytes));
    }
    /** render_float into rgba, resized to width * height * 4 floats. */
    void render_float(const flame_camera &cam, std::vector<float> &rgba, std::int32_t width,
                      std::int32_t height) {
        live();
        check_image_size("render_float", width, height);
        const std::size_t stride = 16u * static_cast<std::size_t>(width);
        rgba.resize(4u * static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
        render_float(cam, rgba.data(), rgba.size() * sizeof(float), width, height,
                     static_cast<std::int32_t>(stride));
    }
    /** render_float into a new width * height * 4 vector. */
    std::vector<float> render_float(const flame_camera &cam, std::int32_t width,
                                    std::int32_t height) {
        std::vector<float> rgba;
        render_float(cam, rgba, width, height);
        return rgba;
    }

    /** The triangles render() draws for cam, 3 vertices each, into out. */
    void mesh(const flame_camera &cam, std::vector<flame_vertex> &out) {
        flame_t *f = live();
        std::uint32_t count = 0;
        check(flame_build_mesh(f, &cam, nullptr, 0, &count));
        out.resize(count);
        check(flame_build_mesh(f, &cam, out.data(), count, &count));
        out.resize(count);
    }
    /** The triangles render() draws for cam, as a new vector. */
    std::vector<flame_vertex> mesh(const flame_camera &cam) {
        std::vector<flame_vertex> out;
        mesh(cam, out);
        return out;
    }

    /** Number of live particles; 0 for an empty Flame. */
    std::uint32_t particle_count() const noexcept { return flame_particle_count(f_); }

    /** Copy the live particles, oldest first. */
    Particles particles() const {
        const flame_t *f = live();
        Particles p;
        std::uint32_t count = 0;
        check(flame_get_particles(f, nullptr, nullptr, 0, &count));
        p.positions_xyz.resize(3u * static_cast<std::size_t>(count));
        p.temperatures.resize(count);
        check(flame_get_particles(f, p.positions_xyz.data(), p.temperatures.data(), count,
                                  &count));
        p.positions_xyz.resize(3u * static_cast<std::size_t>(count));
        p.temperatures.resize(count);
        return p;
    }

    /** The flame's counters, all fields this header knows. */
    flame_stats stats() const {
        flame_stats s{};
        s.struct_size = static_cast<std::uint32_t>(sizeof s);
        check(flame_get_stats(live(), &s));
        return s;
    }

    /** The hash of everything that decides the flame's future. */
    std::uint64_t state_hash() const {
        std::uint64_t h = 0;
        check(flame_state_hash(live(), &h));
        return h;
    }

private:
    explicit Flame(flame_t *f) noexcept : f_(f) {}

    void create(const flame_config *cfg) {
        flame_t *f = nullptr;
        detail::check(flame_create(cfg, &f), nullptr);
        f_ = f;
    }

    flame_t *live() const {
        if (!f_)
            throw Error(FLAME_ERR_INVALID_ARGUMENT,
                        "flame3d::Flame: this Flame is empty (moved from or released)");
        return f_;
    }

    void check(flame_result r) const { detail::check(r, f_); }

    // The sizes the render calls accept, checked before a vector is resized
    // so that a bad size cannot become a huge allocation.
    static void check_image_size(const char *fn, std::int32_t width, std::int32_t height) {
        if (width < 1 || height < 1 || width > 65536 || height > 65536 ||
            static_cast<std::int64_t>(width) * height > (std::int64_t{1} << 28))
            throw Error(FLAME_ERR_INVALID_ARGUMENT,
                        std::string("flame3d::Flame::") + fn + ": width = " +
                            std::to_string(width) + " and height = " + std::to_string(height) +
                            " must be in [1, 65536] with width * height <= 2^28");
    }

    flame_t *f_ = nullptr;
};

}  // namespace flame3d

#endif /* FLAME3D_HPP */
