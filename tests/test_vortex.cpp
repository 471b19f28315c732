// The vortex field of MODEL.md section 2: profile, direction, life cycle.
#include <cmath>
#include <vector>
extern "C" {
#include "check.h"
}
#include "presets.hpp"
#include "scenes.hpp"
#include "simulation.hpp"
#include "vortex_field.hpp"
#include "vortex_kernel.hpp"

#include <cstring>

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


// ---- the profile's polynomial and the vectorised sums (issue 7) -------------

// Points for the sweeps of u in [0, 1]: a uniform grid, random points, and
// the neighbours of 0, 1/2 (where sine_falloff changes form) and 1.
template <class F>
static void sweep_u(F &&f) {
    const int grid = 1 << 20;
    for (int i = 0; i <= grid; ++i) f(static_cast<double>(i) / grid);
    uint64_t x = 88172645463325252ull;
    for (int i = 0; i < (1 << 20); ++i) {
        x ^= x << 13; x ^= x >> 7; x ^= x << 17;
        f(static_cast<double>(x >> 11) * 0x1p-53);
    }
    for (double c : {0.0, 0.5, 1.0}) {
        double up = c, down = c;
        for (int i = 0; i < 20000; ++i) {
            up = std::nextafter(up, 2.0);
            down = std::nextafter(down, -1.0);
            if (up <= 1.0) f(up);
            if (down >= 0.0) f(down);
        }
    }
    for (int e = 1; e <= 1074; ++e) f(std::ldexp(1.0, -e));
}

// sine_falloff(u) = 1 - sin(pi/2 u) to 2.7 ulp of the result (the bound of
// a 9e7-point sweep against quad precision, src/vortex_field.hpp), here
// checked against long double 2 sin^2(pi/4 (1 - u)), which has no
// cancellation; and within 2^-52 of the std::sin form it replaces.
static void test_falloff_accuracy(void **) {
    const long double quarter_pi = 0.785398163397448309615660845819875721L;
    double worst_ulp = 0, worst_abs = 0, worst_old = 0;
    sweep_u([&](double u) {
        const long double s = std::sin(quarter_pi * (1.0L - static_cast<long double>(u)));
        const long double exact = 2 * s * s;
        const double g = sine_falloff(u);
        assert_true(g >= 0.0 && g <= 1.0);
        const double err = static_cast<double>(std::fabs(static_cast<long double>(g) - exact));
        const double ref = static_cast<double>(exact);
        const double ulp = ref > 0 ? std::ldexp(1.0, std::max(std::ilogb(ref) - 52, -1074)) : 0x1p-1074;
        worst_ulp = std::max(worst_ulp, err / ulp);
        worst_abs = std::max(worst_abs, err);
        worst_old = std::max(worst_old, std::fabs(g - (1.0 - std::sin(M_PI / 2.0 * u))));
    });
    print_message("sine_falloff: %.3f ulp, abs %.3g; from 1 - std::sin: %.3g\n", worst_ulp, worst_abs,
                  worst_old);
    assert_true(worst_ulp <= 2.75);
    assert_true(worst_abs <= 1.6e-16);
    assert_true(worst_old <= 0x1p-52);
    assert_true(sine_falloff(0.0) == 1.0 && sine_falloff(1.0) == 0.0);
}

// v(d)/d through the polynomial against the former std::sin form, over
// distances from the core to the rim, for radii and core ratios at their
// bounds: within 5 x 2^-53 v_peak (4.7e-16 at most over 1.4e8 random
// distances): the two forms' rounding of 1 - sin and of u.
static double speed_over_distance_sin(double d2, double R, double rc, double v) {
    if (d2 >= R * R) return 0.0;
    if (d2 <= rc * rc) return v / rc;
    const double d = std::sqrt(d2);
    return v * (1.0 - std::sin(M_PI / 2.0 * (d - rc) / (R - rc))) / d;
}

static void test_profile_against_sin(void **) {
    double worst = 0;
    for (double R : {1e-4, 0.3, 1.0, 1e4}) {
        for (double ratio : {0.01, 0.3, 0.99}) {
            const double rc = ratio * R, v = 3.0;
            for (int i = 0; i <= 200000; ++i) {
                const double d = rc + (R - rc) * (i / 200000.0);
                const double a = speed_over_distance(d * d, R, rc, v);
                const double b = speed_over_distance_sin(d * d, R, rc, v);
                worst = std::max(worst, std::fabs(a - b) * d / v);
            }
        }
    }
    print_message("|v(d) - v_sin(d)| <= %.3g v_peak\n", worst);
    assert_true(worst <= 5 * 0x1p-53);
}

// Vortices of every kind (dead, tiny, core ratio near 1) and points in the
// core, the ring, beyond the rim, at the centre and on the boundaries.
struct KernelCase {
    std::vector<VortexState> vortices;
    std::vector<double> x, y, z;
};

static KernelCase kernel_case() {
    KernelCase c;
    uint64_t r = 12345;
    auto unit = [&r] {
        r ^= r << 13; r ^= r >> 7; r ^= r << 17;
        return static_cast<double>(r >> 11) * 0x1p-53;
    };
    for (int j = 0; j < 37; ++j) {
        const double th = 6.283185307179586 * unit(), y = 2 * unit() - 1, s = std::sqrt(1 - y * y);
        const double R = j == 3 ? 1e-4 : 0.05 + 0.5 * unit();
        const double ratio = j == 5 ? 0.99 : 0.05 + 0.5 * unit();
        const double speed = j % 7 == 0 ? 0.0 : 3 * unit();
        c.vortices.push_back({{unit() - 0.5, unit(), unit() - 0.5}, {s * std::cos(th), y, s * std::sin(th)},
                              R, ratio * R, speed});
    }
    for (int i = 0; i < 61; ++i) {
        c.x.push_back(1.2 * unit() - 0.6);
        c.y.push_back(1.2 * unit() - 0.1);
        c.z.push_back(1.2 * unit() - 0.6);
    }
    // On a vortex's centre, core sphere and rim.
    const VortexState &v = c.vortices[1];
    for (double d : {0.0, v.core, v.radius, std::nextafter(v.core, 1.0), std::nextafter(v.radius, 0.0)}) {
        c.x.push_back(v.centre.x + d);
        c.y.push_back(v.centre.y);
        c.z.push_back(v.centre.z);
    }
    return c;
}

static bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Every kernel gives every particle the bits of field_velocity(): lanes over
// particles at any count (padded chunks), one particle's vortices (listed or
// not), and newborns with their own states.
static void test_kernels_match_reference(void **) {
    const KernelCase c = kernel_case();
    const auto nv = static_cast<uint32_t>(c.vortices.size());
    const auto np = static_cast<uint32_t>(c.x.size());
    VortexArrays store;
    store.reserve(nv);
    const VortexLanes lanes = store.lanes(nv);
    for (uint32_t j = 0; j < nv; ++j) lanes.set(j, c.vortices[j]);
    std::vector<uint32_t> all(nv), odd;
    for (uint32_t j = 0; j < nv; ++j) all[j] = j;
    for (uint32_t j = 1; j < nv; j += 2) odd.push_back(j);
    const VortexKernel kernels[] = {VortexKernel::portable, VortexKernel::avx2, VortexKernel::avx512};
    for (VortexKernel k : kernels) {
        if (!vortex_kernel_available(k)) continue;
        set_vortex_kernel(k);
        for (uint32_t n : {1u, 5u, 16u, 17u, np}) {
            std::vector<double> vx(n, 0.0), vy(n, 0.0), vz(n, 0.0);
            vortex_sum(lanes, c.x.data(), c.y.data(), c.z.data(), n, vx.data(), vy.data(), vz.data());
            for (uint32_t i = 0; i < n; ++i) {
                const Vec3 w = field_velocity(c.vortices.data(), nv, {c.x[i], c.y[i], c.z[i]});
                if (!(same(vx[i], w.x) && same(vy[i], w.y) && same(vz[i], w.z)))
                    fail_msg("%s kernel, n %u, particle %u: (%.17g %.17g %.17g) != (%.17g %.17g %.17g)",
                             vortex_kernel_name(), n, i, vx[i], vy[i], vz[i], w.x, w.y, w.z);
            }
        }
        for (uint32_t i = 0; i < np; ++i) {
            const Vec3 x{c.x[i], c.y[i], c.z[i]};
            const Vec3 w = field_velocity(c.vortices.data(), nv, x);
            Vec3 a, b;
            vortex_accumulate(lanes, nullptr, nv, x, a);
            vortex_accumulate(lanes, all.data(), nv, x, b);
            assert_true(same(a.x, w.x) && same(a.y, w.y) && same(a.z, w.z));
            assert_true(same(b.x, w.x) && same(b.y, w.y) && same(b.z, w.z));
            Vec3 o, e;
            vortex_accumulate(lanes, odd.data(), static_cast<uint32_t>(odd.size()), x, o);
            for (uint32_t j : odd) e += vortex_velocity(c.vortices[j], x);
            assert_true(same(o.x, e.x) && same(o.y, e.y) && same(o.z, e.z));
        }
        // Newborns: lane l sees the vortices shifted by l (its own states).
        for (uint32_t b = 0; b < np; b += own_lanes) {
            OwnStates own;
            double px[own_lanes], py[own_lanes], pz[own_lanes];
            double wx[own_lanes] = {}, wy[own_lanes] = {}, wz[own_lanes] = {};
            for (uint32_t l = 0; l < own_lanes; ++l) {
                const uint32_t i = std::min(b + l, np - 1);
                px[l] = c.x[i]; py[l] = c.y[i]; pz[l] = c.z[i];
            }
            for (uint32_t j0 = 0; j0 < nv; j0 += OwnStates::block) {
                const uint32_t m = std::min(OwnStates::block, nv - j0);
                for (uint32_t j = 0; j < m; ++j)
                    for (uint32_t l = 0; l < own_lanes; ++l) own.set(j, l, c.vortices[(j0 + j + l) % nv]);
                vortex_accumulate_own(own, m, px, py, pz, wx, wy, wz);
            }
            for (uint32_t l = 0; l < own_lanes; ++l) {
                Vec3 e;
                for (uint32_t j = 0; j < nv; ++j) e += vortex_velocity(c.vortices[(j + l) % nv], {px[l], py[l], pz[l]});
                assert_true(same(wx[l], e.x) && same(wy[l], e.y) && same(wz[l], e.z));
            }
        }
    }
    set_vortex_kernel(VortexKernel::automatic);
}

// One flame gives the same state bit for bit whichever kernel runs.
static void test_kernels_same_flame(void **) {
    uint64_t hash[3] = {0, 0, 0};
    int runs = 0;
    const VortexKernel kernels[] = {VortexKernel::portable, VortexKernel::avx2, VortexKernel::avx512};
    for (VortexKernel k : kernels) {
        if (!vortex_kernel_available(k)) continue;
        set_vortex_kernel(k);
        Simulation sim(*preset_find("candle"), 3, 4096);
        for (int i = 0; i < 48; ++i) sim.step(1.0 / 24);
        hash[runs++] = sim.state_hash();
    }
    set_vortex_kernel(VortexKernel::automatic);
    for (int i = 1; i < runs; ++i) assert_true(hash[i] == hash[0]);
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
        cmocka_unit_test(test_falloff_accuracy),
        cmocka_unit_test(test_profile_against_sin),
        cmocka_unit_test(test_kernels_match_reference),
        cmocka_unit_test(test_kernels_same_flame),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
