// The interaction ("diffusion") force F_r of paper 2.2 (2).
#include <cmath>
#include <vector>
extern "C" {
#include "check.h"
}
#include "interaction.hpp"
#include "scenes.hpp"
#include "simulation.hpp"

using namespace flame3d;

struct Cloud {
    std::vector<double> x, y, z, vx, vy, vz;
    explicit Cloud(size_t n) : x(n), y(n), z(n), vx(n), vy(n), vz(n) {}
    void add(double k, double eps) {
        add_interaction_exact(x.data(), y.data(), z.data(), static_cast<uint32_t>(x.size()), k, eps,
                              vx.data(), vy.data(), vz.data());
    }
};

// Two particles push apart along their line with k each (k > 0 spreads).
static void test_pair(void **) {
    Cloud c(2);
    c.x = {0, 3}; c.y = {0, 4}; c.z = {0, 0};
    c.add(0.5, 1e-9);
    assert_near(c.vx[0], -0.3, 1e-15);
    assert_near(c.vy[0], -0.4, 1e-15);
    assert_near(c.vx[1], 0.3, 1e-15);
    assert_near(c.vy[1], 0.4, 1e-15);
    // k < 0 draws them together.
    Cloud d(2);
    d.x = {0, 1}; d.y = {0, 0}; d.z = {0, 0};
    d.add(-2.0, 1e-9);
    assert_near(d.vx[0], 2.0, 1e-15);
}

// Coincident particles are a normal case: a zero, finite force.
static void test_coincident(void **) {
    Cloud c(50);
    c.add(1.0, 1e-9);
    for (size_t i = 0; i < 50; ++i) {
        assert_true(c.vx[i] == 0.0 && c.vy[i] == 0.0 && c.vz[i] == 0.0);
    }
    // Closer than eps adds nothing; farther counts as a unit vector.
    Cloud d(2);
    d.x = {0, 0.5e-9};
    d.add(1.0, 1e-9);
    assert_true(d.vx[0] == 0.0);
    d.x = {0, 2e-9};
    d.add(1.0, 1e-9);
    assert_near(d.vx[0], -1.0, 1e-12);
}

// The pair forces are equal and opposite: the total is zero; every force is
// at most k (n - 1) long.
static void test_third_law(void **) {
    const size_t n = 200;
    Cloud c(n);
    for (size_t i = 0; i < n; ++i) {
        const double t = static_cast<double>(i);
        c.x[i] = std::sin(t * 12.9898) * 0.5;
        c.y[i] = std::sin(t * 78.233) * 0.5;
        c.z[i] = std::sin(t * 37.719) * 0.5;
    }
    c.add(0.01, 1e-9);
    double sx = 0, sy = 0, sz = 0;
    for (size_t i = 0; i < n; ++i) {
        sx += c.vx[i]; sy += c.vy[i]; sz += c.vz[i];
        assert_true(std::hypot(c.vx[i], c.vy[i], c.vz[i]) <= 0.01 * static_cast<double>(n - 1) * (1 + 1e-12));
    }
    assert_near(sx, 0.0, 1e-12);
    assert_near(sy, 0.0, 1e-12);
    assert_near(sz, 0.0, 1e-12);
}

// A point emitter emits coincident particles every step: with buoyancy they
// part by age, and the interaction acts on them; every position stays finite.
static void test_point_source(void **) {
    double top[2];
    for (int run = 0; run < 2; ++run) {
        Scene s = test::quiet_scene();
        s.params[FLAME_PARAM_EMIT_RATE] = 480;
        s.params[FLAME_PARAM_PARTICLE_LIFETIME] = 0.4;
        s.params[FLAME_PARAM_BUOYANCY_K] = 1.0;
        s.params[FLAME_PARAM_INTERACTION_K] = run ? 0.01 : 0.0;
        Simulation sim(s, 1, 1000);
        for (int i = 0; i < 48; ++i) sim.step(1.0 / 24);
        const ParticleStore &p = sim.particles();
        top[run] = 0;
        for (uint32_t i = 0; i < p.count; ++i) {
            assert_true(std::isfinite(p.x[i]) && std::isfinite(p.y[i]) && std::isfinite(p.z[i]));
            top[run] = std::max(top[run], p.y[i]);
        }
    }
    // The oldest particle is at the top; the others, all below it, push it up.
    assert_true(top[1] > top[0] + 0.05);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pair),
        cmocka_unit_test(test_coincident),
        cmocka_unit_test(test_third_law),
        cmocka_unit_test(test_point_source),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
