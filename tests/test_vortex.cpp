// The vortex field of MODEL.md section 2: profile, direction, life cycle.
#include <cmath>
#include <vector>
extern "C" {
#include "check.h"
}
#include "scenes.hpp"
#include "simulation.hpp"
#include "vortex_field.hpp"

using namespace flame3d;

static double profile(double d, double R, double rc, double v) {
    return d * speed_over_distance(d * d, R, rc, v);
}

// v(d) is continuous at r_c and at R, peaks at r_c, is 0 beyond R.
static void test_profile_continuous(void **) {
    const double R = 2.0, rc = 0.5, v = 3.0;
    assert_near(profile(rc, R, rc, v), v, 1e-15);
    assert_near(profile(rc * (1 + 1e-9), R, rc, v), v, 1e-7);
    assert_near(profile(rc * (1 - 1e-9), R, rc, v), v, 1e-7);
    assert_near(profile(R * (1 - 1e-9), R, rc, v), 0.0, 1e-7);
    assert_true(profile(R, R, rc, v) == 0.0);
    assert_true(profile(R * 1.5, R, rc, v) == 0.0);
    // Peak at the core, monotone on either side.
    double last = 0;
    for (int i = 1; i <= 100; ++i) {
        const double d = rc * i / 100.0, s = profile(d, R, rc, v);
        assert_true(s > last);
        last = s;
    }
    for (int i = 1; i <= 100; ++i) {
        const double d = rc + (R - rc) * i / 100.0, s = profile(d, R, rc, v);
        assert_true(s < last);
        last = s;
    }
}

// w is tangent to the sphere through x, perpendicular to the axis, zero on
// the axis and at the centre, never NaN.
static void test_direction(void **) {
    VortexState st{{1, 2, 3}, {0, 0.6, 0.8}, 1.5, 0.4, 2.0};
    for (int i = 0; i < 200; ++i) {
        const Vec3 x = {1 + std::sin(i * 1.3) * 1.2, 2 + std::cos(i * 0.7), 3 + std::sin(i * 0.37)};
        const Vec3 w = vortex_velocity(st, x);
        const Vec3 r = x - st.centre;
        assert_near(dot(w, r), 0.0, 1e-12);
        assert_near(dot(w, st.axis), 0.0, 1e-12);
    }
    const Vec3 at_centre = vortex_velocity(st, st.centre);
    assert_true(at_centre.x == 0 && at_centre.y == 0 && at_centre.z == 0);
    const Vec3 on_axis = vortex_velocity(st, st.centre + 0.7 * st.axis);
    assert_near(length(on_axis), 0.0, 1e-15);
    const Vec3 at_rim = vortex_velocity(st, st.centre + Vec3{st.radius, 0, 0});
    assert_true(std::isfinite(at_rim.x) && length(at_rim) == 0.0);
    // A tiny vortex and a core ratio near 1 stay finite.
    VortexState tiny{{0, 0, 0}, {0, 1, 0}, 1e-4, 0.99e-4, 5.0};
    for (double d : {0.0, 1e-9, 0.98e-4, 0.995e-4, 1e-4}) {
        const Vec3 w = vortex_velocity(tiny, {d, 0, 0});
        assert_true(std::isfinite(w.x) && std::isfinite(w.y) && std::isfinite(w.z));
    }
}

// Inside the core the flow is the rigid rotation (v_peak / r_c) a x r: the
// sense of rotation is the right-hand rule about the axis.
static void test_core_rigid_rotation(void **) {
    VortexState st{{0, 0, 0}, {0, 1, 0}, 1.0, 0.5, 2.0};
    const Vec3 w = vortex_velocity(st, {0.25, 0.1, 0});
    // a x r = (0,1,0) x (0.25,0.1,0) = (0, 0, -0.25); times 2 / 0.5.
    assert_near(w.x, 0.0, 1e-15);
    assert_near(w.y, 0.0, 1e-15);
    assert_near(w.z, -1.0, 1e-15);
}

// R(t) = R(0)(1 + t/T), v(t) = v(0)(1 - t/T); nothing outside the life.
static void test_growth_and_decline(void **) {
    Vortex v{{0, 0, 0}, {1, 0, 0}, 0.2, 0.05, 3.0, 10.0, 4.0};
    for (double age : {0.0, 1.0, 2.5, 3.999}) {
        const VortexState s = v.at(10.0 + age);
        assert_near(s.radius, 0.2 * (1 + age / 4.0), 1e-15);
        assert_near(s.speed, 3.0 * (1 - age / 4.0), 1e-15);
        assert_near(s.core, 0.05, 0);
    }
    assert_true(v.at(9.99).speed == 0.0);
    assert_true(v.at(14.0).speed == 0.0);
}

// A particle in a fixed vortex's core turns at v_peak / r_c = 2 rad/s. Each
// explicit Euler step of a rigid rotation turns by exactly atan(w h) and
// scales the radius by sqrt(1 + (w h)^2): the closed form of the scheme, which
// tends to 2 rad after 1 s as h -> 0.
static void test_particle_turns_in_core(void **) {
    for (double h : {1e-3, 5e-4}) {
        Scene s = test::quiet_scene();
        s.emitters[0].centre = {0.2, 0, 0};
        s.fixed.push_back({{0, 0, 0}, {0, 1, 0}, 1.0, 0.5, 1.0});
        s.params[FLAME_PARAM_SIM_MAX_SUBSTEP] = h;
        Simulation sim(s, 1, 16);
        sim.step(1.0);
        const ParticleStore &p = sim.particles();
        assert_int_equal(p.count, 1);
        const double n = std::round(1.0 / h), wh = 2.0 * h;
        // Right-hand rule about +y turns +x toward -z.
        const double angle = std::atan2(-p.z[0], p.x[0]);
        assert_near(angle, n * std::atan(wh), 1e-12);
        assert_near(std::hypot(p.x[0], p.z[0]), 0.2 * std::pow(1 + wh * wh, n / 2), 1e-12);
        assert_near(angle, 2.0, 4.0 * h * h);
        assert_true(p.y[0] == 0.0);
    }
}

// Random vortices: centres in the region, unit axes, ranges respected, the
// first generation's ages spread over their lives, rebirth at the exact time
// with fresh draws, and the draws are a pure function of (seed, slot, r).
static void test_life_cycle(void **) {
    Scene s = test::quiet_scene();
    Params &p = s.params;
    p[FLAME_PARAM_VORTEX_COUNT] = 4096;
    s.vortex_region = {{-1, 0, -2}, {1, 3, 2}};
    VortexField f;
    f.reset(s, 7, 0.0);
    double age_sum = 0;
    for (const auto &slot : f.slots()) {
        const Vortex &v = slot.current;
        assert_true(v.centre.x >= -1 && v.centre.x <= 1 && v.centre.y >= 0 && v.centre.y <= 3);
        assert_true(v.centre.z >= -2 && v.centre.z <= 2);
        assert_near(length(v.axis), 1.0, 1e-12);
        assert_true(v.radius0 >= p[FLAME_PARAM_VORTEX_RADIUS_MIN] &&
                    v.radius0 <= p[FLAME_PARAM_VORTEX_RADIUS_MAX]);
        assert_near(v.core, p[FLAME_PARAM_VORTEX_CORE_RATIO] * v.radius0, 1e-15);
        assert_true(v.lifetime >= p[FLAME_PARAM_VORTEX_LIFETIME_MIN] &&
                    v.lifetime <= p[FLAME_PARAM_VORTEX_LIFETIME_MAX]);
        assert_true(v.birth <= 0.0 && v.birth + v.lifetime > 0.0);
        age_sum += -v.birth / v.lifetime;
    }
    assert_near(age_sum / 4096, 0.5, 0.02);

    // Rebirth exactly at the end of the life.
    const auto s0 = f.slots()[0];
    const double end = s0.current.birth + s0.current.lifetime;
    f.advance_to(s, 7, end);
    const auto s1 = f.slots()[0];
    assert_int_equal(s1.rebirth, 1);
    assert_true(s1.current.birth == end);
    assert_true(s1.current.centre.x != s0.current.centre.x);
    const Vortex again = VortexField::draw_generation(s, 7, 0, 1, end);
    assert_true(again.centre.x == s1.current.centre.x && again.lifetime == s1.current.lifetime);
    // Just before its birth, the previous generation is used.
    std::vector<VortexState> st(f.size());
    f.states_at(end - 1e-9, st.data());
    assert_true(st[0].centre.x == s0.current.centre.x);
}

// Horizontal and view axis modes.
static void test_axis_modes(void **) {
    Scene s = test::quiet_scene();
    s.params[FLAME_PARAM_VORTEX_COUNT] = 256;
    s.vortex_axes = AxisMode::horizontal;
    VortexField f;
    f.reset(s, 3, 0.0);
    for (const auto &slot : f.slots()) assert_true(slot.current.axis.y == 0.0);
    s.vortex_axes = AxisMode::view;
    f.reset(s, 3, 0.0);
    int plus = 0;
    for (const auto &slot : f.slots()) {
        assert_true(std::fabs(slot.current.axis.z) == 1.0);
        plus += slot.current.axis.z > 0;
    }
    assert_true(plus > 64 && plus < 192);
}

// The field's draws do not depend on the substep.
static void test_field_substep_independent(void **) {
    Scene s = test::quiet_scene();
    s.params[FLAME_PARAM_VORTEX_COUNT] = 32;
    s.params[FLAME_PARAM_VORTEX_LIFETIME_MIN] = 0.1;
    s.params[FLAME_PARAM_VORTEX_LIFETIME_MAX] = 0.3;
    VortexField a, b;
    a.reset(s, 11, 0.0);
    b.reset(s, 11, 0.0);
    for (int i = 1; i <= 100; ++i) a.advance_to(s, 11, i * 0.05);
    for (int i = 1; i <= 200; ++i) b.advance_to(s, 11, i * 0.025);
    for (uint32_t j = 0; j < 32; ++j) {
        assert_int_equal(a.slots()[j].rebirth, b.slots()[j].rebirth);
        assert_true(a.slots()[j].current.birth == b.slots()[j].current.birth);
        assert_true(a.slots()[j].current.centre.y == b.slots()[j].current.centre.y);
    }
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_profile_continuous),
        cmocka_unit_test(test_direction),
        cmocka_unit_test(test_core_rigid_rotation),
        cmocka_unit_test(test_growth_and_decline),
        cmocka_unit_test(test_particle_turns_in_core),
        cmocka_unit_test(test_life_cycle),
        cmocka_unit_test(test_axis_modes),
        cmocka_unit_test(test_field_substep_independent),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
