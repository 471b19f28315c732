// Hard cases of the model that need the internals (docs/hard-cases.md): a
// point exactly at a vortex's centre, on its axis, at r_c and at R; the
// vortex speed bound at the parameter extremes; a tiny, fast vortex acting on
// a particle; thousands of vortices over one point; no allocation after
// creation, counted by replacing operator new.
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <new>
#include <vector>
extern "C" {
#include "check.h"
}
#include "barnes_hut.hpp"
#include "flame3d.h"
#include "presets.hpp"
#include "scenes.hpp"
#include "simulation.hpp"
#include "vortex_field.hpp"

using namespace flame3d;

// ---- counting allocations ----------------------------------------------------
// Every operator new of this process (the static library is linked in) goes
// through here; test_no_allocation_after_create counts them.
static std::atomic<long> g_news{0};

// The replacements pair malloc with free themselves: GCC cannot see that.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

void *operator new(std::size_t n) {
    g_news.fetch_add(1, std::memory_order_relaxed);
    if (void *p = std::malloc(n ? n : 1)) return p;
    throw std::bad_alloc();
}
void *operator new[](std::size_t n) { return operator new(n); }
void *operator new(std::size_t n, const std::nothrow_t &) noexcept {
    g_news.fetch_add(1, std::memory_order_relaxed);
    return std::malloc(n ? n : 1);
}
void *operator new[](std::size_t n, const std::nothrow_t &t) noexcept { return operator new(n, t); }
void operator delete(void *p) noexcept { std::free(p); }
void operator delete[](void *p) noexcept { std::free(p); }
void operator delete(void *p, std::size_t) noexcept { std::free(p); }
void operator delete[](void *p, std::size_t) noexcept { std::free(p); }

// ---- helpers -----------------------------------------------------------------

static bool finite(Vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

static VortexState vortex(Vec3 c, Vec3 axis, double R, double rc, double v) {
    return VortexState{c, axis, R, rc, v};
}

// ---- geometry ------------------------------------------------------------------

// Exactly at the centre the velocity is exactly zero (r = 0, and v(d)/d is the
// core's constant, never 0/0); a denormal distance away it is finite and is the
// rigid rotation.
static void test_at_centre(void **) {
    const Vec3 c = {0.25, -3.5, 7.0};
    const VortexState st = vortex(c, {0, 1, 0}, 0.5, 0.1, 3.0);
    const Vec3 w = vortex_velocity(st, c);
    assert_true(w.x == 0.0 && w.y == 0.0 && w.z == 0.0);
    for (double d : {5e-324, 1e-310, 1e-300, 1e-200, 1e-20}) {
        const VortexState o = vortex({0, 0, 0}, {0, 1, 0}, 0.5, 0.1, 3.0);
        const Vec3 u = vortex_velocity(o, {d, 0, 0});
        assert_true(finite(u));
        // w = (v / r_c) a x r = 30 (0, 1, 0) x (d, 0, 0) = (0, 0, -30 d).
        assert_true(u.x == 0.0 && u.y == 0.0);
        assert_near(u.z, -30.0 * d, 1e-15 * 30.0 * d + 5e-324);
    }
}

// On the axis, at any distance, the velocity is zero: exactly for a
// coordinate axis, to rounding for an oblique one.
static void test_on_axis(void **) {
    const double R = 2.0, rc = 0.5, v = 4.0;
    const double s3 = 1.0 / std::sqrt(3.0);
    const Vec3 axes[] = {{0, 1, 0}, {1, 0, 0}, {0, 0, -1}, {s3, s3, s3}, {0.6, 0, 0.8}};
    for (const Vec3 &a : axes) {
        const VortexState st = vortex({1, 2, 3}, a, R, rc, v);
        const bool coordinate = (a.x == 0) + (a.y == 0) + (a.z == 0) == 2;
        for (double s : {0.0, 1e-300, 1e-12, 0.25, rc, 1.0, R * (1 - 1e-12), R, 3.0}) {
            for (double sign : {1.0, -1.0}) {
                const Vec3 w = vortex_velocity(st, st.centre + (sign * s) * a);
                assert_true(finite(w));
                if (coordinate)
                    assert_true(w.x == 0.0 && w.y == 0.0 && w.z == 0.0);
                else
                    assert_true(length(w) <= 1e-15 * v * (1 + s / rc));
            }
        }
    }
}

// At d = r_c the speed is v_peak from both sides; at d = R it is exactly 0 and
// just inside R it is as small as the distance to the rim.
static void test_at_core_and_rim(void **) {
    const double Rs[] = {1e-4, 0.3, 1.0, 1e4};
    const double ratios[] = {0.01, 0.3, 0.99};
    for (double R : Rs) {
        for (double ratio : ratios) {
            const double rc = ratio * R, v = 7.0;
            const VortexState st = vortex({0, 0, 0}, {0, 1, 0}, R, rc, v);
            // The point lies in the plane perpendicular to the axis: |w| = v(d).
            auto speed = [&](double d) { return length(vortex_velocity(st, {d, 0, 0})); };
            assert_near(speed(rc), v, 4e-16 * v);
            assert_near(speed(std::nextafter(rc, 0.0)), v, 4e-16 * v);
            assert_near(speed(std::nextafter(rc, INFINITY)), v, 1e-13 * v);
            assert_true(speed(R) == 0.0);
            assert_true(speed(std::nextafter(R, INFINITY)) == 0.0);
            const double below = std::nextafter(R, 0.0);
            // v(d) ~ v pi/2 (R - d)/(R - r_c) near the rim.
            assert_true(speed(below) <= v * 2.0 * (R - below) / (R - rc) + 1e-300);
        }
    }
}

// |w| <= v_peak everywhere, for radii and core ratios at their parameter
// bounds: the vortex term of the speed bound of docs/hard-cases.md. A core
// ratio of 1 - 1e-9 (beyond the parameter's 0.99, which a scene's fixed
// vortex may come close to) stays finite and within a hair of the bound.
static void test_speed_bounded_by_peak(void **) {
    const double Rs[] = {1e-4, 1e-2, 1.0, 1e4};
    const double ratios[] = {0.01, 0.5, 0.99, 1.0 - 1e-9};
    const double v = 1e4;
    const double s3 = 1.0 / std::sqrt(3.0);
    for (double R : Rs) {
        for (double ratio : ratios) {
            const double rc = ratio * R;
            const double slack = ratio > 0.99 ? 1e-6 : 1e-12;
            const VortexState st = vortex({0.5, 0.5, 0.5}, {s3, -s3, s3}, R, rc, v);
            for (int i = 0; i <= 20000; ++i) {
                // Distances from 0 to 2R, denser near r_c and R.
                const double u = i / 10000.0;
                double d = u * R;
                if (i % 3 == 1) d = rc * (1 + (u - 1) * 1e-6);
                if (i % 3 == 2) d = R * (1 + (u - 1) * 1e-6);
                const double th = i * 0.61803398875, ph = i * 0.1234;
                const Vec3 dir = {std::cos(th) * std::sin(ph + 0.3), std::cos(ph + 0.3),
                                  std::sin(th) * std::sin(ph + 0.3)};
                const Vec3 w = vortex_velocity(st, st.centre + d * dir);
                assert_true(finite(w));
                if (!(length(w) <= v * (1 + slack)))
                    fail_msg("R = %g, ratio = %.17g, d = %.17g: |w| = %.17g > v = %g", R, ratio, d,
                             length(w), v);
            }
        }
    }
}

// A vortex at the parameter extremes (R = 1e-4, r_c = 1e-6, v = 1e4, so the
// core turns at 1e10 rad/s) sitting on the emitter: Euler flings the particle
// out of the core, but each substep moves it by at most v h and it stays
// finite. The paper's scheme is not accurate there, only bounded.
static void test_tiny_fast_vortex(void **) {
    Scene s = test::quiet_scene();
    s.params[FLAME_PARAM_EMIT_RATE] = 100;
    s.params[FLAME_PARAM_PARTICLE_LIFETIME] = 2;
    s.params[FLAME_PARAM_EMIT_SIZE] = 2e-6;  // a 2 x 2 um square over the core
    s.params[FLAME_PARAM_EMIT_GRID] = 3;
    s.params[FLAME_PARAM_EMIT_JITTER] = 1;
    s.fixed.push_back({{0, 0, 0}, {0, 1, 0}, 1e-4, 1e-6, 1e4});
    Simulation sim(s, 3, 256);
    const double h = 1.0 / 24;
    std::vector<double> x, z;
    for (int step = 0; step < 24; ++step) {
        const ParticleStore &p = sim.particles();
        x.assign(p.x.begin(), p.x.begin() + p.count);
        z.assign(p.z.begin(), p.z.begin() + p.count);
        const uint32_t before = p.count;
        sim.step(h);
        // Particles alive before the step keep their index (oldest first,
        // none of them dies: they live 2 s, the run lasts 1 s).
        for (uint32_t i = 0; i < before && i < p.count; ++i) {
            assert_true(std::isfinite(p.x[i]) && std::isfinite(p.y[i]) && std::isfinite(p.z[i]));
            const double moved = std::hypot(p.x[i] - x[i], p.z[i] - z[i]);
            assert_true(moved <= 1e4 * h * (1 + 1e-12));
            assert_true(p.y[i] == 0.0);  // the axis is vertical: motion stays horizontal
        }
    }
    assert_true(sim.particles().count > 0);
}

// 4096 random vortices with their centres in a 2 um box around the emitter:
// every particle is inside all of them. The summed velocity is finite and at
// most the sum of their peak speeds; two runs agree bit for bit.
static void test_many_vortices_one_point(void **) {
    Scene s = test::quiet_scene();
    Params &p = s.params;
    p[FLAME_PARAM_VORTEX_COUNT] = 4096;
    p[FLAME_PARAM_VORTEX_RADIUS_MIN] = 0.05;
    p[FLAME_PARAM_VORTEX_RADIUS_MAX] = 0.1;
    p[FLAME_PARAM_VORTEX_SPEED_MIN] = 0.5;
    p[FLAME_PARAM_VORTEX_SPEED_MAX] = 1.0;
    p[FLAME_PARAM_VORTEX_LIFETIME_MIN] = 0.5;
    p[FLAME_PARAM_VORTEX_LIFETIME_MAX] = 1.0;
    p[FLAME_PARAM_EMIT_RATE] = 240;
    p[FLAME_PARAM_PARTICLE_LIFETIME] = 0.25;
    s.vortex_region = {{-1e-6, -1e-6, -1e-6}, {1e-6, 1e-6, 1e-6}};
    // The vortex states at one instant, summed at the emitter.
    VortexField field;
    field.reset(s, 5, 0.0);
    std::vector<VortexState> st(field.size());
    field.states_at(0.1, st.data());
    double peak_sum = 0;
    for (const VortexState &v : st) peak_sum += v.speed;
    assert_true(peak_sum > 0 && peak_sum <= 4096.0);
    for (Vec3 x : {Vec3{0, 0, 0}, Vec3{1e-6, -1e-6, 0}, Vec3{0.01, 0.02, -0.01}}) {
        const Vec3 w = field_velocity(st.data(), static_cast<uint32_t>(st.size()), x);
        assert_true(finite(w));
        assert_true(length(w) <= peak_sum * (1 + 1e-12));
    }
    // Through the simulation: bounded displacement, and deterministic.
    Simulation a(s, 5, 512), b(s, 5, 512);
    const double h = 1.0 / 24;
    std::vector<double> x, y, z;
    std::vector<uint64_t> id;
    for (int step = 0; step < 6; ++step) {
        const ParticleStore &q = a.particles();
        x.assign(q.x.begin(), q.x.begin() + q.count);
        y.assign(q.y.begin(), q.y.begin() + q.count);
        z.assign(q.z.begin(), q.z.begin() + q.count);
        id.assign(q.id.begin(), q.id.begin() + q.count);
        a.step(h);
        b.step(h);
        uint32_t j = 0;
        for (uint32_t i = 0; i < q.count; ++i) {
            assert_true(std::isfinite(q.x[i]) && std::isfinite(q.y[i]) && std::isfinite(q.z[i]));
            while (j < id.size() && id[j] < q.id[i]) ++j;
            if (j < id.size() && id[j] == q.id[i]) {
                const double moved = std::sqrt((q.x[i] - x[j]) * (q.x[i] - x[j]) +
                                               (q.y[i] - y[j]) * (q.y[i] - y[j]) +
                                               (q.z[i] - z[j]) * (q.z[i] - z[j]));
                assert_true(moved <= 4096.0 * h);
            }
        }
        assert_int_equal(a.state_hash(), b.state_hash());
    }
    assert_true(a.particles().count > 0);
}

// ---- allocation ----------------------------------------------------------------

// flame3d.h: "flame_create() reserves everything; flame_step() and
// flame_render_rgba() allocate nothing afterwards." Also the other
// successful calls a frame loop makes. (A refused call may allocate its
// message; raising vortex.count may allocate, as the header allows.)
static void test_no_allocation_after_create(void **) {
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.max_particles = 4096;
    cfg.preset = "bonfire";
    flame_t *f = nullptr;
    assert_ok(flame_create(&cfg, &f));
    enum { W = 96, H = 64 };
    const int32_t stride = W * 4 + 16;
    std::vector<uint8_t> img(static_cast<size_t>(stride) * H);
    std::vector<flame_vertex> mesh(4096 * 64 * 3);
    std::vector<float> pos(3 * 4096), temp(4096);
    flame_camera cam;
    assert_ok(flame_default_camera(f, 1.5f, &cam));
    assert_ok(flame_step(f, 1.0 / 24));  // first touch of everything
    const long before = g_news.load();
    for (int frame = 0; frame < 72; ++frame) {
        assert_ok(flame_step(f, frame % 3 == 0 ? 1.0 / 24 : 0.013));
        assert_ok(flame_set_param(f, FLAME_PARAM_BUOYANCY_K, 3.0 + 0.01 * frame));
        assert_ok(flame_set_param(f, FLAME_PARAM_EMIT_RATE, 400.0 + frame));
        assert_ok(flame_default_camera(f, 1.5f, &cam));
        assert_ok(flame_render_rgba(f, &cam, img.data(), W, H, stride));
        uint32_t n = 0;
        assert_ok(flame_build_mesh(f, &cam, nullptr, 0, &n));
        assert_ok(flame_build_mesh(f, &cam, mesh.data(), static_cast<uint32_t>(mesh.size()), &n));
        assert_ok(flame_get_particles(f, pos.data(), temp.data(), 4096, &n));
        flame_stats st;
        std::memset(&st, 0, sizeof st);
        st.struct_size = sizeof st;
        assert_ok(flame_get_stats(f, &st));
        uint64_t h = 0;
        assert_ok(flame_state_hash(f, &h));
        double v = 0;
        assert_ok(flame_get_param(f, FLAME_PARAM_VORTEX_COUNT, &v));
    }
    // Lowering vortex.count and a reset reuse what is reserved.
    assert_ok(flame_set_param(f, FLAME_PARAM_VORTEX_COUNT, 3));
    assert_ok(flame_reset(f));
    assert_ok(flame_step(f, 0.5));
    const long after = g_news.load();
    if (after != before) fail_msg("%ld allocations after creation", after - before);
    assert_true(flame_particle_count(f) > 0);
    flame_destroy(f);
}

// Every integrator: a step split into calls at the substep boundaries is bit
// for bit the single call, when the boundary times are the same numbers (here
// dyadic steps, whose sums are exact: (t + 1/48) + 1/48 and t + 1/24 may
// differ in the last bit, and then so do the births they bracket); dt = 0
// changes nothing.
static void test_integrators_split_calls(void **) {
    const Scene &candle = *preset_find("candle");
    for (int integrator = 0; integrator < 3; ++integrator) {
        Scene s = candle;
        s.params[FLAME_PARAM_SIM_INTEGRATOR] = integrator;
        s.params[FLAME_PARAM_SIM_MAX_SUBSTEP] = 1.0 / 64;
        s.params[FLAME_PARAM_INTERACTION_THETA] = integrator == 2 ? 0.5 : 0.0;
        Simulation one(s, 9, 4096), split(s, 9, 4096);
        for (int i = 0; i < 32; ++i) {
            one.step(1.0 / 32);
            split.step(1.0 / 64);
            const uint64_t before = split.state_hash();
            split.step(0.0);
            assert_true(split.state_hash() == before);
            split.step(1.0 / 64);
        }
        assert_true(one.state_hash() == split.state_hash());
        assert_int_equal(one.substeps(), 64);
        assert_true(one.particles().count > 0);
    }
}

// Barnes-Hut keeps the model's bound on the interaction within a factor:
// each far cell adds its count times a unit vector, or (in a group's local
// expansion, q = expansion_ratio(theta)) at most 1 + q + q^2 / sqrt(3) + q^3 / 2
// times its count (barnes_hut.hpp), so |F_r| is at most |k| (N - 1) times that;
// and coincident particles (a point source) give a finite zero force in one
// cell. The pairs at either precision (fast: each within 2^-14 of a unit
// vector's length, below that factor). (Here the groups have too few cells for an
// expansion; test_interaction.cpp's test_tree_expansions checks the bound
// with them.)
static void test_barnes_hut_bounded(void **) {
    const uint32_t n = 2000;
    std::vector<double> x(n), y(n), z(n);
    for (uint32_t i = 0; i < n; ++i) {
        const double t = static_cast<double>(i);
        x[i] = std::sin(t * 1.7) * 0.3;
        y[i] = std::fmod(t * 0.618034, 1.0);
        z[i] = std::cos(t * 2.3) * 0.3;
    }
    for (uint32_t i = 0; i < 200; ++i) x[i] = y[i] = z[i] = 0.25;  // a coincident clump
    for (double theta : {0.3, 1.0, 2.0})
        for (Precision precision : {Precision::full, Precision::fast}) {
            InteractionTree tree;
            tree.reserve(n);
            tree.build(x.data(), y.data(), z.data(), n, 1e-9);
            std::vector<double> vx(n), vy(n), vz(n);
            uint64_t pairs = 0;
            tree.add_forces(-3.0, theta, vx.data(), vy.data(), vz.data(), &pairs,
                            TaskSystem::serial(), precision);
            const double q = InteractionTree::expansion_ratio(theta),
                         grow = 1 + q + q * q / std::sqrt(3.0) + q * q * q / 2;
            for (uint32_t i = 0; i < n; ++i) {
                const double m = std::sqrt(vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i]);
                assert_true(std::isfinite(m) && m <= 3.0 * (n - 1) * grow * (1 + 1e-6));
            }
        }
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_at_centre),
        cmocka_unit_test(test_on_axis),
        cmocka_unit_test(test_at_core_and_rim),
        cmocka_unit_test(test_speed_bounded_by_peak),
        cmocka_unit_test(test_tiny_fast_vortex),
        cmocka_unit_test(test_many_vortices_one_point),
        cmocka_unit_test(test_no_allocation_after_create),
        cmocka_unit_test(test_integrators_split_calls),
        cmocka_unit_test(test_barnes_hut_bounded),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
