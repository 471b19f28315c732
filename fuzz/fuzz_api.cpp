// libFuzzer target: random sequences of public API calls with random
// arguments decoded from the input bytes (docs/hard-cases.md, "Fuzzing").
//
// What must hold, whatever the bytes (each failure is __builtin_trap(), a
// crash the fuzzer reports):
//   - no crash, no sanitizer report, no hang: the harness keeps the work of
//     each call small (capacity <= 512, a bounded number of substeps per step,
//     image and mesh sizes bounded) but lets every refusal through, however
//     large the request;
//   - a call that fails changes nothing: the state hash is equal before and
//     after; so does every call that only reads;
//   - parameters are validated, so every input the library accepts is finite:
//     positions, temperatures and mesh vertices must be finite;
//   - the counters stay consistent (particles = count, emitted >= particles +
//     dropped);
//   - the same calls give the same flame: the sequence is run twice, on one
//     thread and on two or three (flame_set_threads), and the final state
//     hashes must agree.
//
// Built with clang -fsanitize=fuzzer,address,undefined in build-fuzz (make
// fuzz, make test); fuzz/replay.cpp replays the corpus in every ctest build.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "flame3d.h"

namespace {

#define CHECK(cond)                          \
    do {                                     \
        if (!(cond)) __builtin_trap();       \
    } while (0)

struct Reader {
    const uint8_t *p;
    size_t n;
    bool empty() const { return n == 0; }
    uint8_t u8() {
        if (!n) return 0;
        --n;
        return *p++;
    }
    uint32_t u32() {
        uint32_t v = 0;
        for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(u8()) << (8 * i);
        return v;
    }
    uint64_t u64() { return static_cast<uint64_t>(u32()) | (static_cast<uint64_t>(u32()) << 32); }
    double raw_double() {
        const uint64_t b = u64();
        double d;
        std::memcpy(&d, &b, sizeof d);
        return d;
    }
    float raw_float() {
        const uint32_t b = u32();
        float f;
        std::memcpy(&f, &b, sizeof f);
        return f;
    }
    // A uniform in [0, 1].
    double unit() { return u32() / 4294967295.0; }
    // A double for a value whose sensible range is [lo, hi]: the bounds, just
    // beyond them, specials, uniform, log-uniform, or raw bits.
    double value(double lo, double hi) {
        switch (u8() % 16) {
        case 0: return lo;
        case 1: return hi;
        case 2: return std::nextafter(lo, -INFINITY);
        case 3: return std::nextafter(hi, INFINITY);
        case 4: return NAN;
        case 5: return (u8() & 1) ? INFINITY : -INFINITY;
        case 6: return 0.0;
        case 7: return -0.0;
        case 8: return raw_double();
        case 9: {  // log-uniform over the positive part
            const double a = std::max(lo, 1e-9), b = std::max(hi, a);
            return a * std::pow(b / a, unit());
        }
        case 10: return std::floor(lo + (hi - lo) * unit());
        default: return lo + (hi - lo) * unit();
        }
    }
};

uint64_t hash_of(const flame_t *f) {
    uint64_t h = 0;
    CHECK(flame_state_hash(f, &h) == FLAME_OK);
    return h;
}

// The calls below must not change the flame unless they succeed and are
// meant to (step, set_param, reset).
struct Keep {
    const flame_t *f;
    uint64_t h;
    explicit Keep(const flame_t *g) : f(g), h(hash_of(g)) {}
    void check() const { CHECK(hash_of(f) == h); }
};

double param(const flame_t *f, int32_t p) {
    double v = 0;
    CHECK(flame_get_param(f, p, &v) == FLAME_OK);
    return v;
}

void check_state(const flame_t *f, uint32_t capacity, std::vector<float> &pos,
                 std::vector<float> &temp) {
    const uint32_t n = flame_particle_count(f);
    CHECK(n <= capacity);
    uint32_t m = 0;
    CHECK(flame_get_particles(f, pos.data(), temp.data(), capacity, &m) == FLAME_OK);
    CHECK(m == n);
    for (uint32_t i = 0; i < 3 * n; ++i) CHECK(std::isfinite(pos[i]));
    for (uint32_t i = 0; i < n; ++i) CHECK(std::isfinite(temp[i]) && temp[i] >= 0.0f);
    flame_stats s;
    std::memset(&s, 0, sizeof s);
    s.struct_size = sizeof s;
    CHECK(flame_get_stats(f, &s) == FLAME_OK);
    CHECK(s.particles == n);
    CHECK(s.emitted >= static_cast<uint64_t>(s.particles) + s.dropped);
    CHECK(std::isfinite(s.time) && s.time >= 0.0);
}

// A camera: the preset's, a look-at from random (maybe bad) arguments, or a
// caller's own matrices of random floats (finite or not).
bool make_camera(Reader &r, const flame_t *f, flame_camera &cam) {
    switch (r.u8() % 4) {
    case 0:
    case 1: {
        const float aspect = static_cast<float>(r.value(1e-3, 1e3));
        const flame_result res = flame_default_camera(f, aspect, &cam);
        if (res != FLAME_OK) return flame_default_camera(f, 1.0f, &cam) == FLAME_OK;
        return true;
    }
    case 2: {
        float eye[3], target[3], up[3];
        for (float *v : {eye, target, up})
            for (int i = 0; i < 3; ++i) v[i] = static_cast<float>(r.value(-3, 3));
        const float fov = static_cast<float>(r.value(0, 180));
        const float aspect = static_cast<float>(r.value(1e-3, 1e3));
        const float zn = static_cast<float>(r.value(1e-6, 10));
        const float zf = static_cast<float>(r.value(1, 1e6));
        flame_camera c;
        std::memset(&c, 0x5A, sizeof c);
        const flame_camera before = c;
        if (flame_camera_look_at(&c, eye, target, up, fov, aspect, zn, zf) != FLAME_OK) {
            CHECK(std::memcmp(&c, &before, sizeof c) == 0);  // refused: untouched
            return flame_default_camera(f, 1.0f, &cam) == FLAME_OK;
        }
        cam = c;
        return true;
    }
    default: {
        if (flame_default_camera(f, 1.0f, &cam) != FLAME_OK) return false;
        // Perturb some entries: small changes, raw floats, specials.
        const int k = r.u8() % 8;
        for (int i = 0; i < k; ++i) {
            float *m = (r.u8() & 1) ? cam.view : cam.proj;
            const int j = r.u8() % 16;
            switch (r.u8() % 4) {
            case 0: m[j] = r.raw_float(); break;
            case 1: m[j] = 0.0f; break;
            case 2: m[j] *= static_cast<float>(r.value(-4, 4)); break;
            default: m[j] += static_cast<float>(r.value(-2, 2)); break;
            }
        }
        return true;
    }
    }
}

// One pass over the input: create, then a sequence of calls. Returns the
// final state hash (0 when creation was refused).
uint64_t run(const uint8_t *data, size_t size, uint32_t threads) {
    Reader r{data, size};

    // ---- creation: a random config, good or bad -------------------------
    flame_config cfg;
    flame_config_init(&cfg);
    const uint8_t c0 = r.u8();
    const bool null_cfg = r.u8() == 0xFF;
    uint32_t capacity = 1 + r.u32() % 512;
    cfg.max_particles = capacity;
    cfg.seed = r.u64();
    const char *names[] = {nullptr, "candle", "bonfire", "candle", "bonfire", nullptr, "", "Candle"};
    cfg.preset = names[(c0 >> 3) % 8];
    const size_t size_0_1 = offsetof(flame_config, preset) + sizeof(const char *);
    switch (c0 & 7) {
    case 5: cfg.struct_size = static_cast<uint32_t>(size_0_1); break;  // an older caller
    case 6: cfg.struct_size = r.u32() % 64; break;                     // maybe bad
    case 7: cfg.max_particles = (r.u8() & 1) ? 0u : (1u << 24) + 1 + r.u32() % 4096; break;
    default: break;
    }
    flame_t *f = reinterpret_cast<flame_t *>(&cfg);  // must become NULL or a flame
    const flame_result cr = flame_create(null_cfg ? nullptr : &cfg, &f);
    if (cr != FLAME_OK) {
        CHECK(f == nullptr);
        CHECK(flame_last_error(nullptr)[0] != '\0');
        return 0;
    }
    CHECK(f != nullptr);
    if (null_cfg) capacity = 16384;  // the defaults
    {
        // The second run splits the work over threads: the same flame.
        Keep k(f);
        CHECK(flame_set_threads(f, 0) == FLAME_ERR_INVALID_ARGUMENT);
        CHECK(flame_set_threads(f, 65) == FLAME_ERR_INVALID_ARGUMENT);
        k.check();
        CHECK(flame_set_threads(f, threads) == FLAME_OK);
    }
    std::vector<float> pos(3 * static_cast<size_t>(capacity)), temp(capacity);
    std::vector<uint8_t> image;
    std::vector<flame_vertex> mesh;
    const int32_t nparams = flame_param_count();

    // ---- the calls -------------------------------------------------------
    for (int op = 0; op < 48 && !r.empty(); ++op) {
        switch (r.u8() % 12) {
        case 0:
        case 1:
        case 2: {  // set a parameter: any id, any value
            const int32_t id = static_cast<int32_t>(r.u8() % (nparams + 4)) - 2;
            double lo = -1e4, hi = 1e4;
            flame_param_info(id, nullptr, &lo, &hi, nullptr);
            const double v = r.value(lo, hi);
            Keep k(f);
            const flame_result res = flame_set_param(f, id, v);
            if (res != FLAME_OK) {
                k.check();
                CHECK(flame_last_error(f)[0] != '\0');
            } else {
                CHECK(std::isfinite(v));
                double back = 0;
                CHECK(flame_get_param(f, id, &back) == FLAME_OK);
                CHECK(std::memcmp(&back, &v, sizeof v) == 0 || (v == 0 && back == 0));
            }
            break;
        }
        case 3:
        case 4:
        case 5: {  // step: any dt, the work bounded
            double dt;
            switch (r.u8() % 8) {
            case 0: dt = r.raw_double(); break;
            case 1: dt = -r.unit(); break;
            case 2: dt = 1e6 * r.unit(); break;
            case 3: dt = 1e-9; break;
            default: dt = r.unit() * 0.1; break;
            }
            // The library's substep is sim.max_substep or shorter (the shortest
            // vortex lifetime): h_min is a lower bound on it, h_max an upper.
            const double vc = param(f, FLAME_PARAM_VORTEX_COUNT);
            const double h_max = param(f, FLAME_PARAM_SIM_MAX_SUBSTEP);
            const double h_min = std::min(h_max, param(f, FLAME_PARAM_VORTEX_LIFETIME_MIN));
            // Surely refused: bad dt, or more than 2^20 substeps even of h_max.
            const bool refused_anyway =
                !(dt >= 0) || !std::isfinite(dt) || dt / h_max > 1048576.0;
            // Work of one substep: particle pairs, particle-vortex pairs.
            const double per = static_cast<double>(capacity) * (capacity + vc + 64) + vc + 64;
            if (!refused_anyway && std::ceil(dt / h_min) * per > 2e5) {
                // Too much for a fuzz iteration: shrink dt to fit.
                dt = h_min * std::floor(2e5 / per);
                if (!(dt > 0)) break;
            }
            flame_stats before;
            std::memset(&before, 0, sizeof before);
            before.struct_size = sizeof before;
            CHECK(flame_get_stats(f, &before) == FLAME_OK);
            Keep k(f);
            const flame_result res = flame_step(f, dt);
            if (res != FLAME_OK) {
                k.check();
                CHECK(flame_last_error(f)[0] != '\0');
            } else {
                CHECK(!refused_anyway);
                flame_stats after;
                std::memset(&after, 0, sizeof after);
                after.struct_size = sizeof after;
                CHECK(flame_get_stats(f, &after) == FLAME_OK);
                CHECK(after.time == before.time + dt);
                CHECK(after.steps - before.steps <= 1048576u);
                CHECK(dt == 0 || after.steps > before.steps);
                CHECK(after.emitted >= before.emitted);
                check_state(f, capacity, pos, temp);
            }
            break;
        }
        case 6: {  // render: any size, a buffer sized for the request
            flame_camera cam;
            if (!make_camera(r, f, cam)) break;
            int32_t w, hgt, stride;
            switch (r.u8() % 6) {
            case 0: w = 1; hgt = 1; break;
            case 1: w = 16384; hgt = 16; break;
            case 2: w = 16; hgt = 16384; break;
            case 3: w = static_cast<int32_t>(r.u32()); hgt = static_cast<int32_t>(r.u32()); break;
            default: w = 1 + r.u8() % 64; hgt = 1 + r.u8() % 64; break;
            }
            const uint8_t sm = r.u8() % 4;
            const int64_t s64 = sm == 0 ? static_cast<int32_t>(r.u32())
                                        : int64_t{4} * w + (sm == 1 ? r.u8() : 0);
            stride = s64 > INT32_MAX ? INT32_MAX : static_cast<int32_t>(s64);
            const bool ok_size = w >= 1 && w <= 65536 && hgt >= 1 && hgt <= 65536 &&
                                 static_cast<int64_t>(w) * hgt <= (int64_t{1} << 28) &&
                                 static_cast<int64_t>(stride) >= int64_t{4} * w;
            // Keep the pixel work small; a request too big to be cheap is made
            // only when it must be refused.
            const int64_t bytes = ok_size ? static_cast<int64_t>(stride) * hgt : 64;
            if (ok_size && (bytes > (int64_t{1} << 20) ||
                            static_cast<int64_t>(w) * hgt * (flame_particle_count(f) + 1) > (int64_t{1} << 22)))
                break;
            image.assign(static_cast<size_t>(bytes) + 16, 0xAB);
            Keep k(f);
            const flame_result res = flame_render_rgba(f, &cam, image.data(), w, hgt, stride);
            k.check();
            if (res == FLAME_OK) {
                CHECK(ok_size);
                for (int32_t y = 0; y < hgt; ++y) {
                    const uint8_t *row = image.data() + static_cast<size_t>(y) * stride;
                    for (int32_t x = 0; x < w; ++x) {
                        const uint8_t *px = row + 4 * x;
                        CHECK(px[3] == std::max({px[0], px[1], px[2]}));
                    }
                }
                for (size_t i = static_cast<size_t>(bytes); i < image.size(); ++i) CHECK(image[i] == 0xAB);
            } else {
                for (uint8_t b : image) CHECK(b == 0xAB);  // refused: untouched
            }
            break;
        }
        case 7: {  // the mesh: count, then into a buffer of that size (or smaller)
            flame_camera cam;
            if (!make_camera(r, f, cam)) break;
            uint32_t n = 0;
            Keep k(f);
            const flame_result res = flame_build_mesh(f, &cam, nullptr, 0, &n);
            k.check();
            if (res != FLAME_OK || n > (1u << 20)) break;
            const uint32_t cap = (r.u8() & 7) == 0 && n > 0 ? n - 1 : n;
            mesh.assign(static_cast<size_t>(n) + 1, flame_vertex{});
            uint32_t m = 0;
            const flame_result res2 = flame_build_mesh(f, &cam, mesh.data(), cap, &m);
            k.check();
            CHECK(m == n);
            CHECK((res2 == FLAME_OK) == (cap >= n));
            if (res2 == FLAME_OK)
                for (uint32_t i = 0; i < n; ++i)
                    for (int c = 0; c < 3; ++c)
                        CHECK(std::isfinite(mesh[i].position[c]) && std::isfinite(mesh[i].color[c]) &&
                              mesh[i].color[c] >= 0.0f);
            break;
        }
        case 8: {  // particles with a random capacity; stats with a random size
            Keep k(f);
            const uint32_t n = flame_particle_count(f);
            const uint32_t cap = r.u8() % (capacity + 2);
            uint32_t m = 0;
            const flame_result res = flame_get_particles(f, (r.u8() & 1) ? pos.data() : nullptr,
                                                         (r.u8() & 1) ? temp.data() : nullptr,
                                                         std::min(cap, capacity), &m);
            CHECK(m == n);
            (void)res;
            flame_stats s;
            std::memset(&s, 0, sizeof s);
            s.struct_size = (r.u8() & 1) ? sizeof s : r.u8();
            flame_get_stats(f, &s);
            CHECK(flame_get_stats(f, nullptr) != FLAME_OK);
            CHECK(flame_state_hash(f, nullptr) != FLAME_OK);
            CHECK(flame_get_particles(f, nullptr, nullptr, 0, nullptr) != FLAME_OK);
            k.check();
            break;
        }
        case 9: {  // get a parameter, look one up, ask its info
            const int32_t id = static_cast<int32_t>(r.u32() % (nparams + 8)) - 4;
            double v = 0;
            Keep k(f);
            const flame_result res = flame_get_param(f, id, (r.u8() & 3) ? &v : nullptr);
            if (res == FLAME_OK) CHECK(std::isfinite(v));
            const char *name = nullptr;
            double lo, hi, def;
            if (flame_param_info(id, &name, &lo, &hi, &def) == FLAME_OK) {
                CHECK(name && lo <= def && def <= hi);
                int32_t back = -1;
                CHECK(flame_param_find(name, &back) == FLAME_OK && back == id);
            }
            char text[16];
            for (char &ch : text) ch = static_cast<char>(r.u8() % 128);
            text[15] = '\0';
            int32_t found = -1;
            if (flame_param_find(text, &found) == FLAME_OK) CHECK(found >= 0 && found < nparams);
            k.check();
            break;
        }
        case 10: {  // reset: back to t = 0 with the current parameters
            CHECK(flame_reset(f) == FLAME_OK);
            CHECK(flame_particle_count(f) == 0);
            break;
        }
        default: {  // a camera from random arguments, alone
            flame_camera cam;
            make_camera(r, f, cam);
            break;
        }
        }
    }
    check_state(f, capacity, pos, temp);
    const uint64_t h = hash_of(f);
    flame_destroy(f);
    return h;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    const uint64_t a = run(data, size, 1);
    const uint64_t b = run(data, size, 2 + static_cast<uint32_t>(size % 2));
    CHECK(a == b);  // the same calls, the same flame, on one thread or on several
    return 0;
}
