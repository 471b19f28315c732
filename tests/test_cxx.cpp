// include/flame3d.hpp, the header-only C++17 wrapper, against the shared
// library: the same results as the C calls it wraps, errors as flame3d::Error
// with the library's own message and the flame unchanged, buffers checked,
// and moved-from handles that are safe to use, assign and destroy.
// Plain checks: each failure is printed and the exit status is nonzero.
#include "flame3d.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace {

int failures = 0;

#define CHECK(cond)                                                              \
    do {                                                                         \
        if (!(cond)) {                                                           \
            std::fprintf(stderr, "%s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, \
                         #cond);                                                 \
            ++failures;                                                          \
        }                                                                        \
    } while (0)

// body must throw flame3d::Error with code; returns its message ("" if not thrown).
template <class Body>
std::string expect_error(const char *what, flame_result code, Body body) {
    try {
        body();
    } catch (const flame3d::Error &e) {
        if (e.code() != code) {
            std::fprintf(stderr, "%s: Error code %d (%s), expected %d\n", what,
                         static_cast<int>(e.code()), e.what(), static_cast<int>(code));
            ++failures;
        }
        return e.what();
    } catch (const std::exception &e) {
        std::fprintf(stderr, "%s: threw a std::exception that is not flame3d::Error: %s\n", what,
                     e.what());
        ++failures;
        return "";
    }
    std::fprintf(stderr, "%s: did not throw\n", what);
    ++failures;
    return "";
}

bool contains(const std::string &s, const char *part) { return s.find(part) != std::string::npos; }

constexpr double step = 1.0 / 24.0;

// The type's promises, checked at compile time.
static_assert(!std::is_copy_constructible<flame3d::Flame>::value, "Flame is move-only");
static_assert(!std::is_copy_assignable<flame3d::Flame>::value, "Flame is move-only");
static_assert(std::is_nothrow_move_constructible<flame3d::Flame>::value, "noexcept move");
static_assert(std::is_nothrow_move_assignable<flame3d::Flame>::value, "noexcept move");
static_assert(std::is_base_of<std::runtime_error, flame3d::Error>::value, "Error is an exception");

// The wrapper gives what the C calls give on an identical flame.
void test_same_as_c() {
    flame3d::Flame f("candle", 7);
    CHECK(static_cast<bool>(f));
    CHECK(f.get() != nullptr);

    flame_config cfg;
    flame_config_init(&cfg);
    cfg.preset = "candle";
    cfg.seed = 7;
    flame_t *c = nullptr;
    CHECK(flame_create(&cfg, &c) == FLAME_OK);

    for (int i = 0; i < 12; ++i) {
        f.step(step);
        CHECK(flame_step(c, step) == FLAME_OK);
    }
    std::uint64_t hc = 0;
    CHECK(flame_state_hash(c, &hc) == FLAME_OK);
    CHECK(f.state_hash() == hc);

    const flame_camera cam = f.default_camera(1.0f);
    flame_camera ccam;
    CHECK(flame_default_camera(c, 1.0f, &ccam) == FLAME_OK);
    CHECK(std::memcmp(&cam, &ccam, sizeof cam) == 0);

    const int w = 48, h = 64;
    std::vector<std::uint8_t> img = f.render(cam, w, h);
    CHECK(img.size() == static_cast<std::size_t>(w * h * 4));
    std::vector<std::uint8_t> cimg(img.size(), 0xAB);
    CHECK(flame_render_rgba(c, &ccam, cimg.data(), w, h, 4 * w) == FLAME_OK);
    CHECK(img == cimg);
    bool lit = false;
    for (std::uint8_t v : img) lit = lit || v != 0;
    CHECK(lit);

    // The vector overload reuses (and resizes) the caller's vector.
    std::vector<std::uint8_t> again(3, 1);
    f.render(cam, again, w, h);
    CHECK(again == img);

    // Pointer + size + stride: a padded stride leaves the padding alone.
    const int stride = 4 * w + 12;
    std::vector<std::uint8_t> padded(static_cast<std::size_t>(stride * h), 0x5A);
    f.render(cam, padded.data(), padded.size(), w, h, stride);
    bool rows_ok = true, pad_ok = true;
    for (int y = 0; y < h; ++y) {
        rows_ok = rows_ok && std::memcmp(&padded[static_cast<std::size_t>(y * stride)],
                                         &img[static_cast<std::size_t>(y * 4 * w)],
                                         static_cast<std::size_t>(4 * w)) == 0;
        for (int x = 4 * w; x < stride; ++x)
            pad_ok = pad_ok && padded[static_cast<std::size_t>(y * stride + x)] == 0x5A;
    }
    CHECK(rows_ok);
    CHECK(pad_ok);

    // The float image: the 8-bit one is its clamped, rounded copy.
    const std::vector<float> fimg = f.render_float(cam, w, h);
    CHECK(fimg.size() == static_cast<std::size_t>(w * h * 4));
    std::vector<float> cfimg(fimg.size(), -1.0f);
    CHECK(flame_render_float(c, &ccam, cfimg.data(), w, h, 16 * w) == FLAME_OK);
    CHECK(fimg == cfimg);
    bool rounds = true;
    for (std::size_t i = 0; i < fimg.size(); ++i) {
        const float v = fimg[i] < 0.0f ? 0.0f : (fimg[i] > 1.0f ? 1.0f : fimg[i]);
        rounds = rounds && std::fabs(v * 255.0f - static_cast<float>(img[i])) <= 0.5001f;
    }
    CHECK(rounds);
    std::vector<float> fsmall(15);
    std::string fmsg = expect_error("render_float buffer too small", FLAME_ERR_INVALID_ARGUMENT,
                                    [&] { f.render_float(cam, fsmall.data(), 60, 2, 2, 32); });
    CHECK(contains(fmsg, "need 64"));

    // The mesh and the particles.
    const std::vector<flame_vertex> mesh = f.mesh(cam);
    std::uint32_t count = 0;
    CHECK(flame_build_mesh(c, &ccam, nullptr, 0, &count) == FLAME_OK);
    CHECK(mesh.size() == count);
    CHECK(!mesh.empty() && mesh.size() % 3 == 0);
    std::vector<flame_vertex> cmesh(count);
    CHECK(flame_build_mesh(c, &ccam, cmesh.data(), count, &count) == FLAME_OK);
    CHECK(std::memcmp(mesh.data(), cmesh.data(), mesh.size() * sizeof(flame_vertex)) == 0);

    const flame3d::Particles p = f.particles();
    CHECK(p.size() == f.particle_count());
    CHECK(p.size() == flame_particle_count(c));
    CHECK(p.positions_xyz.size() == 3 * p.size());
    std::vector<float> cpos(3 * p.size()), ctemp(p.size());
    CHECK(flame_get_particles(c, cpos.data(), ctemp.data(), static_cast<std::uint32_t>(p.size()),
                              &count) == FLAME_OK);
    CHECK(cpos == p.positions_xyz);
    CHECK(ctemp == p.temperatures);

    const flame_stats s = f.stats();
    CHECK(s.struct_size == sizeof(flame_stats));
    CHECK(s.particles == f.particle_count());
    CHECK(std::fabs(s.time - 12 * step) < 1e-9);
    CHECK(s.steps > 0);

    // reset(): back to a fresh flame of the same seed.
    f.reset();
    CHECK(f.state_hash() == flame3d::Flame("candle", 7).state_hash());
    CHECK(f.particle_count() == 0);

    flame_destroy(c);
}

void test_params() {
    flame3d::Flame f("bonfire", 3);
    const std::int32_t k = flame3d::param_id("buoyancy.k");
    CHECK(k == FLAME_PARAM_BUOYANCY_K);
    const flame3d::ParamInfo info = flame3d::param_info("buoyancy.k");
    CHECK(info.id == k);
    CHECK(info.name == "buoyancy.k");
    CHECK(info.min_value < info.max_value);
    CHECK(flame3d::param_info(FLAME_PARAM_EMIT_GRID).name == "emit.grid");
    CHECK(flame3d::param_count() == flame_param_count());

    f.set_param("buoyancy.k", 2.5);
    CHECK(f.get_param("buoyancy.k") == 2.5);
    CHECK(f.get_param(FLAME_PARAM_BUOYANCY_K) == 2.5);
    f.set_param(FLAME_PARAM_EMIT_GRID, 4);
    CHECK(f.get_param("emit.grid") == 4.0);

    // Refused values: Error with the library's message, the flame unchanged.
    f.step(step);
    const std::uint64_t before = f.state_hash();
    std::string msg = expect_error("set_param out of range", FLAME_ERR_INVALID_ARGUMENT,
                                   [&] { f.set_param("buoyancy.k", 1e9); });
    CHECK(contains(msg, "buoyancy.k"));
    CHECK(msg == flame_last_error(f.get()));  // exactly the library's message
    CHECK(f.get_param("buoyancy.k") == 2.5);
    CHECK(f.state_hash() == before);

    msg = expect_error("set_param NaN", FLAME_ERR_INVALID_ARGUMENT,
                       [&] { f.set_param(FLAME_PARAM_EMIT_RATE, std::nan("")); });
    CHECK(!msg.empty());
    msg = expect_error("set_param non-integer", FLAME_ERR_INVALID_ARGUMENT,
                       [&] { f.set_param("emit.grid", 2.5); });
    CHECK(contains(msg, "emit.grid"));
    msg = expect_error("get_param bad id", FLAME_ERR_INVALID_ARGUMENT,
                       [&] { (void)f.get_param(flame_param_count()); });
    CHECK(!msg.empty());
    CHECK(f.state_hash() == before);

    msg = expect_error("unknown name", FLAME_ERR_NOT_FOUND,
                       [&] { f.set_param("no.such.param", 1.0); });
    CHECK(contains(msg, "no.such.param"));
    msg = expect_error("param_info bad id", FLAME_ERR_INVALID_ARGUMENT,
                       [] { (void)flame3d::param_info(-1); });
    CHECK(!msg.empty());
    CHECK(f.state_hash() == before);

    expect_error("step NaN", FLAME_ERR_INVALID_ARGUMENT, [&] { f.step(std::nan("")); });
    expect_error("step < 0", FLAME_ERR_INVALID_ARGUMENT, [&] { f.step(-1.0); });
    CHECK(f.state_hash() == before);
}

void test_errors() {
    // Creation: the library's per-thread message.
    std::string msg = expect_error("unknown preset", FLAME_ERR_NOT_FOUND,
                                   [] { flame3d::Flame f("no-such-preset", 1); });
    CHECK(contains(msg, "no-such-preset"));
    CHECK(msg == flame_last_error(nullptr));
    flame_config cfg = flame3d::default_config();
    cfg.max_particles = 0;
    msg = expect_error("max_particles 0", FLAME_ERR_INVALID_ARGUMENT,
                       [&] { flame3d::Flame f(cfg); });
    CHECK(contains(msg, "max_particles"));

    // The camera.
    msg = expect_error("look_at eye == target", FLAME_ERR_INVALID_ARGUMENT, [] {
        (void)flame3d::look_at({0, 0, 1}, {0, 0, 1}, {0, 1, 0}, 45.0f, 1.0f, 0.1f, 10.0f);
    });
    CHECK(!msg.empty());
    const flame_camera cam = flame3d::look_at({0, 0.5f, 3}, {0, 0.5f, 0}, {0, 1, 0}, 40.0f, 1.0f,
                                              0.1f, 20.0f);

    flame3d::Flame f;  // the candle, seed 1
    f.step(step);
    const std::uint64_t before = f.state_hash();
    expect_error("default_camera aspect 0", FLAME_ERR_INVALID_ARGUMENT,
                 [&] { (void)f.default_camera(0.0f); });

    // Render buffers: too small is refused before the library writes.
    std::vector<std::uint8_t> small(16 * 16 * 4 - 1, 0x33);
    msg = expect_error("render buffer too small", FLAME_ERR_INVALID_ARGUMENT,
                       [&] { f.render(cam, small.data(), small.size(), 16, 16, 64); });
    CHECK(contains(msg, "1023"));
    bool untouched = true;
    for (std::uint8_t v : small) untouched = untouched && v == 0x33;
    CHECK(untouched);
    // A stride below 4 * width: the library's own refusal and message.
    std::vector<std::uint8_t> big(4096, 0);
    msg = expect_error("render stride", FLAME_ERR_INVALID_ARGUMENT,
                       [&] { f.render(cam, big.data(), big.size(), 16, 16, 60); });
    CHECK(contains(msg, "stride"));
    msg = expect_error("render width 0", FLAME_ERR_INVALID_ARGUMENT,
                       [&] { f.render(cam, big.data(), big.size(), 0, 16, 64); });
    CHECK(contains(msg, "width"));
    std::vector<std::uint8_t> v(5, 9);
    msg = expect_error("render vector bad size", FLAME_ERR_INVALID_ARGUMENT,
                       [&] { f.render(cam, v, 70000, 2); });
    CHECK(contains(msg, "70000"));
    CHECK(v.size() == 5);
    CHECK(f.state_hash() == before);
}

void test_moves() {
    flame3d::Flame a("candle", 5);
    a.step(step);
    const std::uint64_t h = a.state_hash();
    flame_t *raw = a.get();

    flame3d::Flame b(std::move(a));
    CHECK(!a);  // NOLINT(bugprone-use-after-move): the point of the test
    CHECK(a.get() == nullptr);
    CHECK(b.get() == raw);
    CHECK(b.state_hash() == h);

    // Every call on the moved-from handle throws a clear Error; none crashes.
    std::string msg = expect_error("step on moved-from", FLAME_ERR_INVALID_ARGUMENT,
                                   [&] { a.step(step); });
    CHECK(contains(msg, "empty"));
    expect_error("reset on moved-from", FLAME_ERR_INVALID_ARGUMENT, [&] { a.reset(); });
    expect_error("set_param on moved-from", FLAME_ERR_INVALID_ARGUMENT,
                 [&] { a.set_param("buoyancy.k", 1.0); });
    expect_error("get_param on moved-from", FLAME_ERR_INVALID_ARGUMENT,
                 [&] { (void)a.get_param(0); });
    expect_error("state_hash on moved-from", FLAME_ERR_INVALID_ARGUMENT,
                 [&] { (void)a.state_hash(); });
    expect_error("stats on moved-from", FLAME_ERR_INVALID_ARGUMENT, [&] { (void)a.stats(); });
    expect_error("particles on moved-from", FLAME_ERR_INVALID_ARGUMENT,
                 [&] { (void)a.particles(); });
    expect_error("default_camera on moved-from", FLAME_ERR_INVALID_ARGUMENT,
                 [&] { (void)a.default_camera(); });
    const flame_camera cam = b.default_camera();
    expect_error("render on moved-from", FLAME_ERR_INVALID_ARGUMENT,
                 [&] { (void)a.render(cam, 8, 8); });
    expect_error("mesh on moved-from", FLAME_ERR_INVALID_ARGUMENT, [&] { (void)a.mesh(cam); });
    CHECK(a.particle_count() == 0);

    // Move-assign into the empty one, and onto a live one (which is destroyed).
    a = std::move(b);
    CHECK(a.get() == raw);
    CHECK(!b);  // NOLINT(bugprone-use-after-move)
    flame3d::Flame c("bonfire", 2);
    c = std::move(a);
    CHECK(c.get() == raw);
    CHECK(c.state_hash() == h);
    // Self-move-assignment leaves it as it was.
    flame3d::Flame &same = c;
    c = std::move(same);
    CHECK(c.get() == raw);

    // release() / adopt() hand the C handle over and back.
    flame_t *r = c.release();
    CHECK(!c);
    flame3d::Flame d = flame3d::Flame::adopt(r);
    CHECK(d.get() == r);
    CHECK(d.state_hash() == h);
    // a, b and c are empty here and are destroyed safely at scope exit.
}

// 0.2 calls: effects, transform, scene text.
void test_effects_transform_scene() {
    flame3d::Flame f("candle", 4);
    const std::uint32_t mask = f.get_effects();
    CHECK(mask != 0 && (mask & ~static_cast<std::uint32_t>(FLAME_EFFECT_ALL)) == 0);
    CHECK(f.stats().effects == mask);
    f.set_effects(FLAME_EFFECT_BUOYANCY);
    CHECK(f.get_effects() == FLAME_EFFECT_BUOYANCY);
    std::string msg = expect_error("set_effects unknown bit", FLAME_ERR_INVALID_ARGUMENT,
                                   [&] { f.set_effects(0x80000000u); });
    CHECK(contains(msg, "mask"));
    CHECK(f.get_effects() == FLAME_EFFECT_BUOYANCY);
    f.set_effects(mask);
    CHECK(f.threads() == 1);
    f.set_threads(2);
    CHECK(f.threads() == 2);
    msg = expect_error("set_threads 0", FLAME_ERR_INVALID_ARGUMENT, [&] { f.set_threads(0); });
    CHECK(contains(msg, "threads = 0"));
    CHECK(f.threads() == 2);
    CHECK(f.thread_spin() == 360e-6);
    f.set_thread_spin(0.01);
    msg = expect_error("set_thread_spin 2", FLAME_ERR_INVALID_ARGUMENT, [&] { f.set_thread_spin(2.0); });
    CHECK(contains(msg, "seconds"));
    CHECK(f.thread_spin() == 0.01);
    for (int i = 0; i < 12; ++i) f.step(step);

    // A translation by +2 in y moves every particle by +2 in y.
    const flame3d::Particles p0 = f.particles();
    f.set_transform({1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 2, 0, 1});
    const flame3d::Particles p1 = f.particles();
    CHECK(p0.size() > 0 && p1.size() == p0.size());
    bool moved = true;
    for (std::size_t i = 0; i < p0.size() && i < p1.size(); ++i)
        moved = moved && std::fabs(p1.positions_xyz[3 * i + 1] - (p0.positions_xyz[3 * i + 1] + 2)) < 1e-5f;
    CHECK(moved);
    msg = expect_error("singular transform", FLAME_ERR_INVALID_ARGUMENT, [&] {
        f.set_transform({0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1});
    });
    CHECK(!msg.empty());
    f.clear_transform();
    CHECK(f.particles().positions_xyz == p0.positions_xyz);

    // A bad scene: FLAME_ERR_PARSE with the line.
    msg = expect_error("bad scene", FLAME_ERR_PARSE,
                       [] { (void)flame3d::Flame::from_scene("colour = 1\n"); });
    CHECK(contains(msg, "line 1"));
    // A scene based on the candle preset makes a flame.
    flame3d::Flame s = flame3d::Flame::from_scene("base = \"candle\"\n", 2);
    s.step(step);
    CHECK(s.particle_count() > 0);
}

void test_misc() {
    CHECK(flame3d::version_number() == flame_version_number());
    CHECK(flame3d::version_string() == flame_version_string());
    const std::vector<std::string> names = flame3d::presets();
    CHECK(names.size() == static_cast<std::size_t>(flame_preset_count()));
    CHECK(names.size() >= 2 && names[0] == "candle");
    const flame3d::Error e(FLAME_ERR_PARSE, "");
    CHECK(std::string(e.what()) == flame_result_string(FLAME_ERR_PARSE));
    CHECK(std::string(e.code_string()) == "parse error");
}

}  // namespace

int main() {
    test_same_as_c();
    test_params();
    test_errors();
    test_moves();
    test_effects_transform_scene();
    test_misc();
    if (failures) {
        std::fprintf(stderr, "test_cxx: %d check(s) failed\n", failures);
        return 1;
    }
    std::printf("test_cxx: all checks passed\n");
    return 0;
}
