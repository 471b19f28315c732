// What accuracy means, in numbers (issue 3): the integrators converge at
// their orders, Barnes-Hut tends to the exact sum, the image converges in K
// and in samples per pixel.
#include <cmath>
#include <cstring>
#include <vector>
extern "C" {
#include "check.h"
}
#include "barnes_hut.hpp"
#include "camera.hpp"
#include "interaction.hpp"
#include "presets.hpp"
#include "render.hpp"
#include "scenes.hpp"
#include "simulation.hpp"

using namespace flame3d;

// A smooth case: buoyancy (the paper's smooth curve) and one fixed vortex
// whose core (a rigid rotation, no kink) holds the particle for the whole
// horizon; one particle, no rebirth, no death.
static Vec3 smooth_run(int integrator, double h) {
    Scene s = test::quiet_scene();
    s.emitters[0].centre = {0.3, 0.0, 0.0};
    s.fixed.push_back({{0, 0.2, 0}, {0, 0, 1}, 4.0, 2.0, 1.0});
    s.effects = FLAME_EFFECT_FIXED_VORTICES | FLAME_EFFECT_BUOYANCY;
    Params &p = s.params;
    p[FLAME_PARAM_BUOYANCY_K] = 0.5;
    p[FLAME_PARAM_PARTICLE_LIFETIME] = 2.0;
    p[FLAME_PARAM_SIM_INTEGRATOR] = integrator;
    p[FLAME_PARAM_SIM_MAX_SUBSTEP] = h;
    Simulation sim(s, 1, 4);
    sim.step(1.0);
    const ParticleStore &q = sim.particles();
    assert_int_equal(q.count, 1);
    return {q.x[0], q.y[0], q.z[0]};
}

// Observed order from the error at three substeps: log2 of the error ratio.
static void test_convergence_orders(void **) {
    const Vec3 ref = smooth_run(2, 1.0 / 640);
    const double expect[3] = {1, 2, 4};
    for (int integrator = 0; integrator < 3; ++integrator) {
        double e[3];
        const double hs[3] = {0.1, 0.05, 0.025};
        for (int k = 0; k < 3; ++k) e[k] = length(smooth_run(integrator, hs[k]) - ref);
        const double o1 = std::log2(e[0] / e[1]), o2 = std::log2(e[1] / e[2]);
        print_message("integrator %d: errors %.3g %.3g %.3g, orders %.3f %.3f\n", integrator, e[0],
                      e[1], e[2], o1, o2);
        assert_near(o1, expect[integrator], 0.25);
        assert_near(o2, expect[integrator], 0.25);
    }
}

// Births and deaths keep their exact times whatever the integrator.
static void test_integrators_keep_births(void **) {
    Scene s = *preset_find("candle");
    uint32_t counts[3];
    uint64_t emitted[3];
    for (int i = 0; i < 3; ++i) {
        s.params[FLAME_PARAM_SIM_INTEGRATOR] = i;
        Simulation sim(s, 4, 4096);
        for (int k = 0; k < 30; ++k) sim.step(1.0 / 24);
        counts[i] = sim.particles().count;
        emitted[i] = sim.emitted();
        for (uint32_t j = 0; j < sim.particles().count; ++j)
            assert_true(std::isfinite(sim.particles().y[j]));
    }
    assert_true(counts[0] == counts[1] && counts[1] == counts[2]);
    assert_true(emitted[0] == emitted[1] && emitted[1] == emitted[2]);
}

struct Cloud {
    std::vector<double> x, y, z;
};

static Cloud cloud(uint32_t n) {
    Cloud c;
    c.x.resize(n); c.y.resize(n); c.z.resize(n);
    for (uint32_t i = 0; i < n; ++i) {
        // A flame-like cloud: dense at the base, thinning upward.
        const double t = static_cast<double>(i);
        const double u = std::fmod(t * 0.7548776662, 1.0), v = std::fmod(t * 0.5698402910, 1.0);
        const double w = std::fmod(t * 0.4301597090, 1.0);
        const double r = 0.2 * std::sqrt(u) * (1.0 - 0.5 * w);
        c.x[i] = r * std::cos(6.283185307 * v);
        c.z[i] = r * std::sin(6.283185307 * v);
        c.y[i] = w * w;
    }
    return c;
}

// RMS over particles of |F_bh - F_exact| / |F_exact|.
static double bh_error(const Cloud &c, double theta, uint64_t *visited = nullptr) {
    const uint32_t n = static_cast<uint32_t>(c.x.size());
    std::vector<double> ex(n), ey(n), ez(n), bx(n), by(n), bz(n);
    add_interaction_exact(c.x.data(), c.y.data(), c.z.data(), n, 1.0, 1e-9, ex.data(), ey.data(), ez.data());
    InteractionTree tree;
    tree.reserve(n);
    tree.build(c.x.data(), c.y.data(), c.z.data(), n, 1e-9);
    uint64_t pairs = 0;
    const uint64_t v = tree.add_forces(1.0, theta, bx.data(), by.data(), bz.data(), &pairs);
    if (visited) *visited = v;
    double sum = 0;
    for (uint32_t i = 0; i < n; ++i) {
        const double d = std::hypot(bx[i] - ex[i], by[i] - ey[i], bz[i] - ez[i]);
        const double m = std::hypot(ex[i], ey[i], ez[i]);
        sum += (d / m) * (d / m);
    }
    return std::sqrt(sum / n);
}

// theta -> 0 is the exact sum to rounding; the error falls with theta. On
// this 3,000-particle flame-like cloud the RMS relative force error is 0.0041
// at theta = 0.5 (asserted below 0.005) and 0.0145 at 1.2, the bonfire's
// former setting (asserted below 0.016), measured. (The acceptance test against the
// bounds of a group of up to 512 targets, issue 7, is stricter than the
// former per-particle one, which gave 0.0067 and 0.031; groups of 256 gave
// 0.0045. Most of its groups have fewer than expansion_min_cells cells for a
// local expansion, so they sum them pair by pair.
// test_interaction.cpp's test_tree_expansions covers the expansions.)
static void test_barnes_hut(void **) {
    const Cloud c = cloud(3000);
    // The kernel sums in float (relative error ~1e-7 against double).
    assert_true(bh_error(c, 1e-6) < 1e-6);
    double last = 1.0;
    for (double theta : {1.5, 1.2, 1.0, 0.7, 0.5, 0.3, 0.2}) {
        uint64_t visited = 0;
        const double e = bh_error(c, theta, &visited);
        print_message("theta %.2f: RMS relative force error %.3g, cells visited %llu\n", theta, e,
                      static_cast<unsigned long long>(visited));
        assert_true(e < last);
        last = e;
    }
    assert_true(bh_error(c, 0.5) < 0.005);
    assert_true(bh_error(c, 1.2) < 0.016);
    // Deterministic: the same positions give the same forces bit for bit.
    std::vector<double> a(3000), b(3000), zero(3000);
    InteractionTree t;
    t.reserve(3000);
    for (auto *out : {&a, &b}) {
        std::vector<double> vy(3000), vz(3000);
        uint64_t p = 0;
        t.build(c.x.data(), c.y.data(), c.z.data(), 3000, 1e-9);
        t.add_forces(1.0, 0.5, out->data(), vy.data(), vz.data(), &p);
    }
    assert_memory_equal(a.data(), b.data(), 3000 * sizeof(double));
    // Coincident points (a point emitter) are a normal case.
    Cloud same;
    same.x.assign(500, 0.25); same.y.assign(500, 0.5); same.z.assign(500, -1.0);
    InteractionTree ts;
    ts.reserve(500);
    ts.build(same.x.data(), same.y.data(), same.z.data(), 500, 1e-9);
    std::vector<double> vx(500), vy(500), vz(500);
    uint64_t p = 0;
    ts.add_forces(1.0, 0.5, vx.data(), vy.data(), vz.data(), &p);
    for (double v : vx) assert_true(v == 0.0);
}

static std::vector<float> render(const Simulation &sim, const flame_camera &cam) {
    RenderScratch scratch(sim.particles().capacity);
    std::vector<float> img(96 * 96 * 4);
    render_float(sim, cam, img.data(), 96, 96, 96 * 16, scratch);
    return img;
}

static double mean_abs(const std::vector<float> &a, const std::vector<float> &b) {
    double s = 0;
    for (size_t i = 0; i < a.size(); i += 4)
        for (int c = 0; c < 3; ++c) s += std::fabs(std::min(a[i + c], 1.0f) - std::min(b[i + c], 1.0f));
    return s / static_cast<double>(a.size() / 4 * 3) * 255.0;
}

// The image converges as K and the samples grow: the error to K = 64 with 16
// samples falls.
static void test_render_quality_converges(void **) {
    Scene s = *preset_find("candle");
    Simulation sim(s, 2, 4096);
    for (int i = 0; i < 48; ++i) sim.step(1.0 / 24);
    flame_camera cam;
    const CameraSpec &c = s.camera;
    assert_true(camera_look_at(cam, c.eye, c.target, c.up, c.fov_y_degrees, 1.0, c.z_near, c.z_far).empty());
    auto image = [&](int K, int samples) {
        Simulation copy = sim;
        copy.set_param(FLAME_PARAM_RENDER_TRIANGLES, K);
        copy.set_param(FLAME_PARAM_RENDER_SAMPLES, samples);
        return render(copy, cam);
    };
    const std::vector<float> ref = image(64, 16);
    double last = 1e9;
    for (int K : {3, 5, 10, 20, 40}) {
        const double e = mean_abs(image(K, 16), ref);
        print_message("K = %d: mean abs error %.4f / 255\n", K, e);
        assert_true(e < last);
        last = e;
    }
    last = 1e9;
    for (int samples : {1, 4}) {
        const double e = mean_abs(image(64, samples), ref);
        print_message("samples = %d: mean abs error %.4f / 255\n", samples, e);
        assert_true(e < last);
        last = e;
    }
}

// The float image is the 8-bit one before its conversion; every sample
// count of [1, 16] renders, outside it is refused.
static void test_float_output(void **) {
    flame_t *f = nullptr;
    assert_ok(flame_create(nullptr, &f));
    for (int i = 0; i < 24; ++i) assert_ok(flame_step(f, 1.0 / 24));
    flame_camera cam;
    assert_ok(flame_default_camera(f, 1.0f, &cam));
    std::vector<float> fl(64 * 64 * 4);
    std::vector<uint8_t> b8(64 * 64 * 4);
    assert_ok(flame_render_float(f, &cam, fl.data(), 64, 64, 64 * 16));
    assert_ok(flame_render_rgba(f, &cam, b8.data(), 64, 64, 64 * 4));
    float top = 0;
    for (size_t i = 0; i < fl.size(); ++i) {
        const float c = std::min(std::max(fl[i], 0.0f), 1.0f);
        assert_int_equal(b8[i], static_cast<uint8_t>(c * 255.0f + 0.5f));
        top = std::max(top, fl[i]);
    }
    assert_true(top > 1.0f);  // the sums are not clamped
    assert_int_equal(flame_render_float(f, &cam, fl.data(), 64, 64, 64 * 16 - 4), FLAME_ERR_INVALID_ARGUMENT);
    for (double bad : {0.0, 2.5, 17.0}) {
        assert_int_equal(flame_set_param(f, FLAME_PARAM_RENDER_SAMPLES, bad), FLAME_ERR_INVALID_ARGUMENT);
        assert_non_null(std::strstr(flame_last_error(f), "render.samples"));
    }
    for (int n = 1; n <= 16; ++n) {
        assert_ok(flame_set_param(f, FLAME_PARAM_RENDER_SAMPLES, n));
        assert_ok(flame_render_float(f, &cam, fl.data(), 64, 64, 64 * 16));
        double sum = 0;
        for (float v : fl) sum += v;
        assert_true(sum > 0 && std::isfinite(sum));
    }
    flame_destroy(f);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_convergence_orders),
        cmocka_unit_test(test_integrators_keep_births),
        cmocka_unit_test(test_barnes_hut),
        cmocka_unit_test(test_render_quality_converges),
        cmocka_unit_test(test_float_output),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
