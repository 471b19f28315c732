// The interaction ("diffusion") force F_r of paper 2.2 (2).
#include <cmath>
#include <cstring>
#include <random>
#include <vector>
extern "C" {
#include "check.h"
}
#include "barnes_hut.hpp"
#include "interaction.hpp"
#include "interaction_kernel.hpp"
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

// ---- the float kernels (issue 7) ---------------------------------------------

// The kernels this CPU can run: portable always, AVX-512 where it exists.
static std::vector<Kernel> kernels() {
    std::vector<Kernel> k{Kernel::portable};
    if (avx512_kernel_available()) k.push_back(Kernel::avx512);
    return k;
}

// Random clouds of the cases the kernel must get right.
enum Shape { uniform, far_away, coincident, near_and_far };

static Cloud shaped(uint32_t n, Shape shape, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-0.5, 0.5);
    Cloud c(n);
    for (uint32_t i = 0; i < n; ++i) {
        c.x[i] = u(rng); c.y[i] = u(rng); c.z[i] = u(rng);
        if (shape == far_away) c.x[i] += 1e4;  // extent 1 at 1e4
        // A third of the points repeat an earlier one exactly.
        if (shape == coincident && i > 0 && i % 3 == 0) {
            const uint32_t j = static_cast<uint32_t>(rng() % i);
            c.x[i] = c.x[j]; c.y[i] = c.y[j]; c.z[i] = c.z[j];
        }
        // Half in a clump 1e-3 across, half spread over 100.
        if (shape == near_and_far) {
            const double s = i % 2 ? 1e-3 : 100.0;
            c.x[i] *= s; c.y[i] *= s; c.z[i] *= s;
        }
    }
    return c;
}

// Norm-relative error: |f - g|_2 over all particles / |g|_2 (g the double
// reference). Per particle, relative errors are unbounded where forces cancel.
static double norm_rel(const Cloud &f, const Cloud &g) {
    double num = 0, den = 0;
    for (size_t i = 0; i < f.x.size(); ++i) {
        num += std::pow(f.vx[i] - g.vx[i], 2) + std::pow(f.vy[i] - g.vy[i], 2) +
               std::pow(f.vz[i] - g.vz[i], 2);
        den += g.vx[i] * g.vx[i] + g.vy[i] * g.vy[i] + g.vz[i] * g.vz[i];
    }
    return den > 0 ? std::sqrt(num / den) : std::sqrt(num);
}

static void add_float(Cloud &c, const TaskSystem &tasks = TaskSystem::serial()) {
    ExactInteraction e;
    e.reserve(static_cast<uint32_t>(c.x.size()));
    e.add(c.x.data(), c.y.data(), c.z.data(), static_cast<uint32_t>(c.x.size()), 1.0, 1e-9,
          c.vx.data(), c.vy.data(), c.vz.data(), tasks);
}

// Each kernel against the double sum, relative error <= 1e-6, at sizes that
// are and are not multiples of 16 (the vector width) and 64 (a tile).
static void test_kernels_match_double(void **) {
    for (Kernel k : kernels()) {
        set_interaction_kernel(k);
        assert_true(interaction_kernel() == k);
        for (Shape shape : {uniform, far_away, coincident, near_and_far}) {
            for (uint32_t n : {1u, 2u, 15u, 16u, 17u, 48u, 63u, 64u, 65u, 100u, 257u, 1000u}) {
                Cloud ref = shaped(n, shape, n), f = ref;
                ref.add(1.0, 1e-9);
                add_float(f);
                const double e = norm_rel(f, ref);
                if (!(e <= 1e-6))
                    fail_msg("%s kernel, shape %d, n %u: relative error %g", interaction_kernel_name(),
                             shape, n, e);
            }
        }
    }
    set_interaction_kernel(Kernel::automatic);
}

// Precision::fast: each pair's term within 2^-14 of its length and along the
// pair (the estimate scales the three components alike), so a target's sum
// within 2^-14 of its sum of lengths of the double one: single pairs at
// distances over 30 octaves, every mantissa region, and clouds of every
// shape. Where the kernel is AVX-512's the fast sums differ from the full
// ones (the estimate was used) and stay deterministic; portable computes
// full either way.
static void test_kernels_fast(void **) {
    constexpr double fast_bound = 0x1p-14 + 1e-6;  // the estimate, then float's rounding
    std::mt19937_64 rng(61);
    std::uniform_real_distribution<double> u(-1, 1);
    const double lo[3] = {-1, -1, -1}, hi[3] = {1, 1, 1};
    const FloatFrame frame = FloatFrame::of_bounds(lo, hi, 1e-12);
    for (Kernel k : kernels()) {
        set_interaction_kernel(k);
        double worst_length = 0;
        FloatCloud pair;
        pair.resize(2 + 16);
        for (int i = 0; i < 20000; ++i) {
            const double d = std::ldexp(1.0 + std::fabs(u(rng)), -static_cast<int>(rng() % 30));
            double dir[3] = {u(rng), u(rng), u(rng)};
            const double len = std::hypot(dir[0], dir[1], dir[2]);
            for (double &a : dir) a /= len;
            const double t[3] = {0.5 * u(rng), 0.5 * u(rng), 0.5 * u(rng)};
            pair.set(0, frame, t[0], t[1], t[2]);
            pair.set(1, frame, t[0] + d * dir[0], t[1] + d * dir[1], t[2] + d * dir[2]);
            double o[3] = {0, 0, 0};
            interaction_sum(pair.points(0, 1), pair.points(1, 1), frame.eps2, &o[0], &o[1], &o[2],
                            Precision::fast);
            // The target is pushed away from the source: along -dir.
            const double length = std::hypot(o[0], o[1], o[2]);
            const double along = -(o[0] * dir[0] + o[1] * dir[1] + o[2] * dir[2]);
            worst_length = std::max(worst_length, std::fabs(length - 1));
            if (!(std::fabs(length - 1) <= fast_bound && along >= length * (1 - 1e-9)))
                fail_msg("%s kernel: a pair at %g has length %.9g, %.9g along it",
                         interaction_kernel_name(), d, length, along);
        }
        print_message("%s kernel, fast: the largest pair length error %.3g (bound 2^-14 = %.3g)\n",
                      interaction_kernel_name(), worst_length, 0x1p-14);
        if (k == Kernel::avx512) assert_true(worst_length > 1e-6);  // the estimate was used
        for (Shape shape : {uniform, far_away, coincident, near_and_far}) {
            for (uint32_t n : {1u, 17u, 64u, 65u, 1000u}) {
                Cloud ref = shaped(n, shape, n + 7);
                ref.add(1.0, 1e-9);
                FloatCloud fc;
                fc.resize(n + 16);
                double clo[3] = {ref.x[0], ref.y[0], ref.z[0]}, chi[3] = {clo[0], clo[1], clo[2]};
                for (uint32_t i = 0; i < n; ++i) {
                    const double p[3] = {ref.x[i], ref.y[i], ref.z[i]};
                    for (int a = 0; a < 3; ++a) {
                        clo[a] = std::min(clo[a], p[a]);
                        chi[a] = std::max(chi[a], p[a]);
                    }
                }
                const FloatFrame f = FloatFrame::of_bounds(clo, chi, 1e-9);
                for (uint32_t i = 0; i < n; ++i) fc.set(i, f, ref.x[i], ref.y[i], ref.z[i]);
                std::vector<double> out(3 * n, 0.0), again(3 * n, 0.0), full(3 * n, 0.0);
                interaction_sum(fc.points(0, n), fc.points(0, n), f.eps2, out.data(), out.data() + n,
                                out.data() + 2 * n, Precision::fast);
                interaction_sum(fc.points(0, n), fc.points(0, n), f.eps2, again.data(),
                                again.data() + n, again.data() + 2 * n, Precision::fast);
                interaction_sum(fc.points(0, n), fc.points(0, n), f.eps2, full.data(),
                                full.data() + n, full.data() + 2 * n);
                assert_memory_equal(out.data(), again.data(), 3 * n * sizeof(double));
                if (k == Kernel::portable)
                    assert_memory_equal(out.data(), full.data(), 3 * n * sizeof(double));
                for (uint32_t i = 0; i < n; ++i) {
                    const double e = std::hypot(out[i] - ref.vx[i], out[n + i] - ref.vy[i],
                                                out[2 * n + i] - ref.vz[i]);
                    if (!(e <= fast_bound * (n - 1) + 1e-300))
                        fail_msg("%s kernel, shape %d, n %u, target %u: fast error %g of %u pairs",
                                 interaction_kernel_name(), shape, n, i, e, n - 1);
                }
            }
        }
    }
    set_interaction_kernel(Kernel::automatic);
}

// A target's sum is the same bit for bit whichever targets share its call:
// ranges [0, n) and [0, a) + [a, n), and 1, 2 or 3 workers.
static void test_kernels_split_identical(void **) {
    const uint32_t n = 1000;
    const Cloud c = shaped(n, coincident, 7);
    FloatCloud fc;
    fc.resize(n);
    const double lo[3] = {-0.5, -0.5, -0.5}, hi[3] = {0.5, 0.5, 0.5};
    const FloatFrame frame = FloatFrame::of_bounds(lo, hi, 1e-9);
    for (uint32_t i = 0; i < n; ++i) fc.set(i, frame, c.x[i], c.y[i], c.z[i]);
    for (Kernel k : kernels()) {
        set_interaction_kernel(k);
        std::vector<double> whole(3 * n), split(3 * n);
        interaction_sum(fc.points(0, n), fc.points(0, n), frame.eps2, whole.data(),
                        whole.data() + n, whole.data() + 2 * n);
        for (uint32_t a : {1u, 15u, 16u, 17u, 63u, 64u, 333u, 999u}) {
            std::fill(split.begin(), split.end(), 0.0);
            interaction_sum(fc.points(0, a), fc.points(0, n), frame.eps2, split.data(),
                            split.data() + n, split.data() + 2 * n);
            interaction_sum(fc.points(a, n - a), fc.points(0, n), frame.eps2, split.data() + a,
                            split.data() + n + a, split.data() + 2 * n + a);
            assert_memory_equal(whole.data(), split.data(), 3 * n * sizeof(double));
        }
        // Enough particles that the work is cut into ranges.
        const uint32_t big = 3000;
        Cloud one = shaped(big, coincident, 8);
        const Cloud start = one;
        add_float(one);
        for (uint32_t workers : {2u, 3u}) {
            TaskSystem tasks;
            tasks.use_pool(workers);
            Cloud many = start;
            add_float(many, tasks);
            assert_memory_equal(one.vx.data(), many.vx.data(), big * sizeof(double));
            assert_memory_equal(one.vy.data(), many.vy.data(), big * sizeof(double));
            assert_memory_equal(one.vz.data(), many.vz.data(), big * sizeof(double));
        }
    }
    set_interaction_kernel(Kernel::automatic);
}

// Coincident and extreme clouds give finite forces: every point on one
// spot; extents from 1e-30 to 1e300; a point far from a tight clump.
static void test_kernels_finite(void **) {
    for (Kernel k : kernels()) {
        set_interaction_kernel(k);
        Cloud same(300);
        for (size_t i = 0; i < 300; ++i) { same.x[i] = 3.0; same.y[i] = -2.0; same.z[i] = 1e5; }
        add_float(same);
        for (size_t i = 0; i < 300; ++i) assert_true(same.vx[i] == 0 && same.vy[i] == 0 && same.vz[i] == 0);
        for (double extent : {1e-30, 1e-12, 1e12, 1e300}) {
            Cloud c = shaped(200, coincident, 3);
            for (size_t i = 0; i < 200; ++i) {
                c.x[i] = 1.0 + c.x[i] * extent; c.y[i] *= extent; c.z[i] *= extent;
            }
            c.x[7] = 1e300 * (extent > 1 ? 1.0 : 0.0);  // an outlier for the large ones
            add_float(c);
            for (size_t i = 0; i < 200; ++i) {
                assert_true(std::isfinite(c.vx[i]) && std::isfinite(c.vy[i]) && std::isfinite(c.vz[i]));
                // |F| <= k (n - 1).
                assert_true(std::hypot(c.vx[i], c.vy[i], c.vz[i]) <= 199 * (1 + 1e-6));
            }
        }
        // A cloud of denormal extent at the origin (particles born at one
        // point in a step of 1e-319 s): its frame's scale overflowed to
        // infinity, and the kernels' positions became 0 * inf = NaN.
        for (double tiny : {1.6676197744079595e-319, 5e-324, 1e-300}) {
            Cloud pt(9);
            pt.y[8] = tiny;
            pt.x[3] = -tiny;
            add_float(pt);
            for (size_t i = 0; i < 9; ++i)
                assert_true(std::isfinite(pt.vx[i]) && std::isfinite(pt.vy[i]) && std::isfinite(pt.vz[i]));
            const double lo[3] = {-tiny, 0, 0}, hi[3] = {0, tiny, 0};
            assert_true(std::isfinite(FloatFrame::of_bounds(lo, hi, 1e-9).inv_scale));
        }
        // Bounds whose difference overflows a double.
        Cloud wide = shaped(100, uniform, 4);
        wide.x[0] = -1.7e308;
        wide.x[1] = 1.7e308;
        add_float(wide);
        for (size_t i = 0; i < 100; ++i) assert_true(std::isfinite(wide.vx[i]) && std::isfinite(wide.vy[i]));
        assert_near(wide.vx[1], 99.0, 1e-4);  // everything else lies one way
    }
    set_interaction_kernel(Kernel::automatic);
}

// ---- the local expansion ----------------------------------------------------

// Points in the kernel's frame from double positions (hi + lo parts) with
// weights, viewed with or without the lo parts and the weights.
struct KernelPoints {
    std::vector<float> x, y, z, xl, yl, zl, w;
    void add(double px, double py, double pz, float weight = 1.0f) {
        const double p[3] = {px, py, pz};
        std::vector<float> *hi[3] = {&x, &y, &z}, *lo[3] = {&xl, &yl, &zl};
        for (int a = 0; a < 3; ++a) {
            const auto h = static_cast<float>(p[a]);
            hi[a]->push_back(h);
            lo[a]->push_back(static_cast<float>(p[a] - double{h}));
        }
        w.push_back(weight);
    }
    uint32_t size() const { return static_cast<uint32_t>(x.size()); }
    // [b, b + n), n = UINT32_MAX: to the end.
    FloatPoints view(bool lo, bool weighted, uint32_t b = 0, uint32_t n = UINT32_MAX) const {
        if (n == UINT32_MAX) n = size() - b;
        return {x.data() + b,
                y.data() + b,
                z.data() + b,
                lo ? xl.data() + b : nullptr,
                lo ? yl.data() + b : nullptr,
                lo ? zl.data() + b : nullptr,
                weighted ? w.data() + b : nullptr,
                n};
    }
    // Point i as the kernels see it: hi + lo, or hi alone.
    void at(uint32_t i, bool lo, double p[3]) const {
        p[0] = double{x[i]} + (lo ? double{xl[i]} : 0.0);
        p[1] = double{y[i]} + (lo ? double{yl[i]} : 0.0);
        p[2] = double{z[i]} + (lo ? double{zl[i]} : 0.0);
    }
};

// The force at t in double, sum_s w_s (t - s) / |t - s| over the sources as
// the kernels see them; *wsum = sum |w_s|.
static void direct_sum(const KernelPoints &s, bool lo, bool weighted, const double t[3],
                       double out[3], double *wsum) {
    out[0] = out[1] = out[2] = *wsum = 0;
    for (uint32_t i = 0; i < s.size(); ++i) {
        double p[3];
        s.at(i, lo, p);
        const double w = weighted ? double{s.w[i]} : 1.0;
        const double d[3] = {t[0] - p[0], t[1] - p[1], t[2] - p[2]};
        const double r = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        for (int a = 0; a < 3; ++a) out[a] += w * d[a] / r;
        *wsum += std::fabs(w);
    }
}

// The expansion about c at the one target c + d (hi + lo parts).
static void apply_at(const LocalExpansion &e, const float c[3], const double d[3], double out[3],
                     double t[3]) {
    KernelPoints tp;
    tp.add(double{c[0]} + d[0], double{c[1]} + d[1], double{c[2]} + d[2]);
    tp.at(0, true, t);
    out[0] = out[1] = out[2] = 0;
    expansion_apply(e, c, tp.view(true, false), &out[0], &out[1], &out[2]);
}

// An empty expansion of the third order scaled by h (0: second order).
static LocalExpansion fresh(double h) {
    LocalExpansion e{};
    e.h = h;
    return e;
}

// n sources uniform in a ball of radius `radius` about c + dist u, weights
// whole numbers in [1, 1000].
static KernelPoints ball(uint32_t n, const float c[3], const double u[3], double dist,
                         double radius, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> uni(-1, 1), wd(1, 1001);
    KernelPoints s;
    while (s.size() < n) {
        const double p[3] = {uni(rng), uni(rng), uni(rng)};
        if (p[0] * p[0] + p[1] * p[1] + p[2] * p[2] > 1) continue;
        s.add(double{c[0]} + dist * u[0] + radius * p[0], double{c[1]} + dist * u[1] + radius * p[1],
              double{c[2]} + dist * u[2] + radius * p[2], static_cast<float>(std::floor(wd(rng))));
    }
    return s;
}

static const float expansion_c[3] = {0.1f, -0.2f, 0.3f};
static const double towards[3] = {1.0 / 3, 2.0 / 3, -2.0 / 3};  // a unit vector

// A cluster (200 sources within 0.05 of a point 0.5 from c) seen from
// c + d, |d| = h, h/2, h/4, in four directions: the error against the double
// sum falls as |d|^3 to second order (each halving divides it by ~8) and as
// |d|^4 to third (by ~16), and stays within the header's bound,
// 2 q^3 / (1 - q) or 2 q^4 / (1 - q) of sum |w|.
static void test_expansion_converges(void **) {
    const float *c = expansion_c;
    const KernelPoints s = ball(200, c, towards, 0.5, 0.05, 31);
    double rmin = 1e300;
    for (uint32_t i = 0; i < s.size(); ++i) {
        double p[3];
        s.at(i, true, p);
        rmin = std::min(rmin, std::hypot(c[0] - p[0], c[1] - p[1], c[2] - p[2]));
    }
    // Across the cluster and oblique to it (cos -0.33, -0.13 and 0.71). Not
    // along it: there the unit vectors hardly turn, and the error is noise.
    const double dirs[4][3] = {{2.0 / 3, 1.0 / 3, 2.0 / 3},
                               {0.6, 0.0, 0.8},
                               {0.0, 0.6, 0.8},
                               {std::sqrt(0.5), std::sqrt(0.5), 0.0}};
    for (const int order : {2, 3}) {
        // The third order's error at 0.04 would be near float noise: from 0.16.
        const double h = order == 2 ? 0.04 : 0.16;
        double lo_ratio = 1e300, hi_ratio = 0, worst_bound = 0, smallest = 1e300;
        for (Kernel k : kernels()) {
            set_interaction_kernel(k);
            for (bool weighted : {false, true}) {
                LocalExpansion e = fresh(order == 3 ? 0.25 : 0.0);
                expansion_add(s.view(true, weighted), c, 0x1p-80f, e);
                for (const auto &dir : dirs) {
                    double err[3];
                    for (int j = 0; j < 3; ++j) {
                        const double hj = std::ldexp(h, -j);
                        const double d[3] = {hj * dir[0], hj * dir[1], hj * dir[2]};
                        double got[3], t[3], ref[3], wsum;
                        apply_at(e, c, d, got, t);
                        direct_sum(s, true, weighted, t, ref, &wsum);
                        err[j] = std::hypot(got[0] - ref[0], got[1] - ref[1], got[2] - ref[2]) / wsum;
                        const double q = hj / rmin, bound = 2 * std::pow(q, order + 1) / (1 - q);
                        if (!(err[j] <= bound))
                            fail_msg("%s, order %d, |d| %g: error %g of sum |w| > bound %g",
                                     interaction_kernel_name(), order, hj, err[j], bound);
                        worst_bound = std::max(worst_bound, err[j] / bound);
                        smallest = std::min(smallest, err[j]);
                    }
                    // Far above float noise (~1e-7), so the ratios are the truncation's.
                    assert_true(err[2] > 1e-6);
                    const double expect = order == 2 ? 8 : 16;
                    for (int j = 0; j < 2; ++j) {
                        const double ratio = err[j] / err[j + 1];
                        if (!(ratio > 0.6 * expect && ratio < 1.4 * expect))
                            fail_msg("%s, order %d, weighted %d: errors %g %g %g, ratio %g not ~%g",
                                     interaction_kernel_name(), order, weighted, err[0], err[1],
                                     err[2], ratio, expect);
                        lo_ratio = std::min(lo_ratio, ratio);
                        hi_ratio = std::max(hi_ratio, ratio);
                    }
                }
            }
        }
        print_message("expansion, order %d: error ratios per halving of |d| %.3f .. %.3f, smallest "
                      "error %.3g of sum |w|, at most %.3f of the bound\n",
                      order, lo_ratio, hi_ratio, smallest, worst_bound);
    }
    set_interaction_kernel(Kernel::automatic);
}

static void test_expansion_at_centre(void **) {
    const float *c = expansion_c;
    // 1000 sources (8 blocks) from 0.05 to 1.55 away: a ball of radius 0.75
    // at 0.8, weights 1 to 1000.
    const KernelPoints s = ball(1000, c, towards, 0.8, 0.75, 32);
    for (Kernel k : kernels()) {
        set_interaction_kernel(k);
        for (bool lo : {false, true}) {
            for (bool weighted : {false, true}) {
                LocalExpansion e = fresh(weighted ? 0.05 : 0.0);
                expansion_add(s.view(lo, weighted), c, 0x1p-80f, e);
                const double zero[3] = {0, 0, 0};
                double got[3], t[3], ref[3], wsum;
                apply_at(e, c, zero, got, t);
                direct_sum(s, lo, weighted, t, ref, &wsum);
                const double err =
                    std::hypot(got[0] - ref[0], got[1] - ref[1], got[2] - ref[2]) / wsum;
                if (!(err <= 1e-6))
                    fail_msg("%s, lo %d, weighted %d: error %g of sum |w|", interaction_kernel_name(),
                             lo, weighted, err);
            }
        }
    }
    set_interaction_kernel(Kernel::automatic);
}

// The 45 sums of e as an array, in LocalExpansion's order.
static std::vector<double> sums_of(const LocalExpansion &e) {
    std::vector<double> v(e.f, e.f + 3);
    v.push_back(e.a);
    v.insert(v.end(), e.b, e.b + 6);
    v.insert(v.end(), e.v, e.v + 3);
    v.insert(v.end(), e.t, e.t + 10);
    v.push_back(e.p);
    v.insert(v.end(), e.s, e.s + 6);
    v.insert(v.end(), e.u, e.u + 15);
    return v;
}

// Portable and AVX-512 sums agree within 1e-6 of their scale (sum |w| R^-p,
// p = 0 for f, 1 for a and b, 2 for v and t) at list lengths about the vector
// (16) and block (128) edges, with and without lo parts and weights.
static void test_expansion_kernels_agree(void **) {
    if (!avx512_kernel_available()) {
        print_message("no AVX-512 here: only the portable expansion\n");
        return;
    }
    const float *c = expansion_c;
    std::mt19937_64 rng(33);
    std::uniform_real_distribution<double> uni(-1, 1), wd(1, 100);
    KernelPoints s;
    while (s.size() < 300) {
        const double p[3] = {uni(rng), uni(rng), uni(rng)};
        if (std::hypot(p[0] - c[0], p[1] - c[1], p[2] - c[2]) < 0.05) continue;
        s.add(p[0], p[1], p[2], static_cast<float>(wd(rng)));
    }
    double worst = 0;
    for (uint32_t n : {0u, 1u, 15u, 16u, 17u, 127u, 128u, 129u, 300u}) {
        for (bool lo : {false, true}) {
            for (bool weighted : {false, true}) {
                const FloatPoints v = s.view(lo, weighted, 0, n);
                // The third order's sums scaled by h = 0.04 (below every R).
                const double h = 0.04;
                LocalExpansion ep = fresh(h), ea = fresh(h);
                expansion_add_portable(v, c, 0x1p-80f, ep);
                expansion_add_avx512(v, c, 0x1p-80f, ea);
                double scale[4] = {0, 0, 0, 0};
                for (uint32_t i = 0; i < n; ++i) {
                    double p[3];
                    s.at(i, lo, p);
                    const double r = std::hypot(c[0] - p[0], c[1] - p[1], c[2] - p[2]);
                    const double w = weighted ? double{s.w[i]} : 1.0;
                    scale[0] += w;
                    scale[1] += w / r;
                    scale[2] += w / (r * r);
                    scale[3] += w * h / (r * r * r);
                }
                const std::vector<double> a = sums_of(ep), b = sums_of(ea);
                for (size_t i = 0; i < a.size(); ++i) {
                    const double sc = scale[i < 3 ? 0 : i < 10 ? 1 : i < 23 ? 2 : 3];
                    const double diff = std::fabs(a[i] - b[i]);
                    if (!(diff <= 1e-6 * sc))
                        fail_msg("n %u, lo %d, weighted %d, sum %zu: portable %.9g, AVX-512 %.9g",
                                 n, lo, weighted, i, a[i], b[i]);
                    if (sc > 0) worst = std::max(worst, diff / sc);
                }
            }
        }
    }
    print_message("expansion: portable vs AVX-512 at most %.3g of scale\n", worst);
}

// Sources with |c - s|^2 <= eps2 add nothing (e the same bits with them
// appended as without); an empty list adds nothing; a list cut at 128 into
// two calls gives the same bits as one call (the header's promises).
static void test_expansion_skips_and_cuts(void **) {
    const float *c = expansion_c;
    const float eps2 = 0x1p-20f;
    const KernelPoints s = ball(300, c, towards, 0.5, 0.4, 34);
    for (Kernel k : kernels()) {
        set_interaction_kernel(k);
        for (bool lo : {false, true}) {
            for (bool weighted : {false, true}) {
                // Weighted, the third order too (h below every R here).
                const double h = weighted ? 0.05 : 0.0;
                LocalExpansion whole = fresh(h);
                expansion_add(s.view(lo, weighted), c, eps2, whole);
                // Heavy sources on c, at |c - s|^2 = eps2 exactly, inside it,
                // and (with lo parts) one whose hi and lo cancel on c.
                KernelPoints more = s;
                more.add(c[0], c[1], c[2], 1e6f);
                more.add(c[0], double{c[1]} + 0x1p-10, c[2], 1e6f);
                more.add(double{c[0]} - 0x1p-12, double{c[1]} + 0x1p-12, c[2], 1e6f);
                if (lo) {
                    more.add(double{c[0]} + 0x1p-8, c[1], c[2], 1e6f);
                    more.xl.back() = static_cast<float>(-0x1p-8);  // hi + lo = c
                }
                LocalExpansion with = fresh(h);
                expansion_add(more.view(lo, weighted), c, eps2, with);
                assert_memory_equal(&whole, &with, sizeof whole);
                // Below the floor eps2 counts as the floor: a source 2^-41
                // from c adds nothing even with eps2 = 0.
                KernelPoints tiny = s;
                tiny.add(c[0], c[1], double{c[2]} + 0x1p-41, 1e6f);
                LocalExpansion a = fresh(h), b = fresh(h);
                expansion_add(s.view(lo, weighted), c, 0.0f, a);
                expansion_add(tiny.view(lo, weighted), c, 0.0f, b);
                assert_memory_equal(&a, &b, sizeof a);
                // An empty list: e stays zero, or as it was.
                LocalExpansion empty = fresh(h), zero = fresh(h);
                expansion_add(s.view(lo, weighted, 0, 0), c, eps2, empty);
                assert_memory_equal(&empty, &zero, sizeof zero);
                LocalExpansion same = whole;
                expansion_add(s.view(lo, weighted, 0, 0), c, eps2, same);
                assert_memory_equal(&same, &whole, sizeof whole);
                // Cut at 128 and at 256.
                for (uint32_t cut : {128u, 256u}) {
                    LocalExpansion two = fresh(h);
                    expansion_add(s.view(lo, weighted, 0, cut), c, eps2, two);
                    expansion_add(s.view(lo, weighted, cut), c, eps2, two);
                    assert_memory_equal(&two, &whole, sizeof whole);
                }
            }
        }
    }
    set_interaction_kernel(Kernel::automatic);
}

// Weights up to 2^32 at distances just above sqrt(eps2) = 2^-40 (the
// smallest eps2, the floor) give 45 finite sums and a finite force: w / R^2
// and w h / R^3 are ~2^112, and float overflows at 2^128.
static void test_expansion_finite(void **) {
    const float *c = expansion_c;
    const double r = 0x1p-40 * (1 + 0x1p-20);
    std::mt19937_64 rng(35);
    std::normal_distribution<double> g;
    KernelPoints s;
    for (uint32_t i = 0; i < 300; ++i) {
        // Half along +x (their sums all add up), half in random directions
        // (a little farther, so rounding keeps them above eps2).
        double d[3] = {1, 0, 0};
        if (i % 2) {
            for (double &x : d) x = g(rng);
            const double l = std::hypot(d[0], d[1], d[2]) / 1.01;
            for (double &x : d) x /= l;
        }
        s.add(double{c[0]} + r * d[0], double{c[1]} + r * d[1], double{c[2]} + r * d[2],
              0x1p32f);
    }
    for (Kernel k : kernels()) {
        set_interaction_kernel(k);
        for (bool weighted : {false, true}) {
            for (float eps2 : {0.0f, 0x1p-80f}) {
                // Only with lo parts: their hi parts are c itself. The third
                // order with h = 2^-40 (at most every R), w h / R^3 ~ 2^112.
                LocalExpansion e = fresh(weighted ? 0x1p-40 : 0.0);
                expansion_add(s.view(true, weighted), c, eps2, e);
                for (double x : sums_of(e)) assert_true(std::isfinite(x));
                assert_true(e.a > 0);  // they were not skipped
                if (weighted) assert_true(e.p > 0);
                const double d[3] = {0x1p-42, 0, 0};
                double out[3], t[3];
                apply_at(e, c, d, out, t);
                assert_true(std::isfinite(out[0]) && std::isfinite(out[1]) && std::isfinite(out[2]));
            }
        }
    }
    set_interaction_kernel(Kernel::automatic);
}

// ---- Barnes-Hut with grouped lists ------------------------------------------

static Cloud tree_forces(const Cloud &c, double theta, const TaskSystem &tasks, uint64_t *visited,
                         uint64_t *pairs, const TaskSystem *build_tasks = nullptr,
                         uint32_t *subtrees = nullptr, Precision precision = Precision::full) {
    const auto n = static_cast<uint32_t>(c.x.size());
    InteractionTree tree;
    tree.reserve(n);
    tree.reserve_workers(tasks.workers());
    tree.build(c.x.data(), c.y.data(), c.z.data(), n, 1e-9, build_tasks ? *build_tasks : tasks);
    Cloud f = c;
    *pairs = 0;
    *visited = tree.add_forces(1.0, theta, f.vx.data(), f.vy.data(), f.vz.data(), pairs, tasks,
                               precision);
    if (subtrees) *subtrees = tree.build_tasks();
    return f;
}

// theta -> 0 is the exact sum to float; the error falls with theta; the
// forces and the counters are the same for 1, 2 and 3 workers. The walk in
// vectors (with the AVX-512 kernel) and the one cell at a time visit the same
// cells and list the same near pairs.
static void test_tree_grouped(void **) {
    uint64_t first_visited = 0, first_pairs = 0;
    for (Kernel k : kernels()) {
        set_interaction_kernel(k);
        const Cloud c = shaped(5000, uniform, 11);
        Cloud ref = c;
        ref.add(1.0, 1e-9);
        uint64_t v, p;
        assert_true(norm_rel(tree_forces(c, 1e-6, TaskSystem::serial(), &v, &p), ref) < 1e-6);
        double last = 1.0;
        for (double theta : {1.5, 1.0, 0.7, 0.5, 0.3}) {
            const double e = norm_rel(tree_forces(c, theta, TaskSystem::serial(), &v, &p), ref);
            assert_true(e < last);
            last = e;
        }
        uint64_t v1, p1;
        const Cloud one = tree_forces(c, 0.5, TaskSystem::serial(), &v1, &p1);
        if (first_visited == 0) {
            first_visited = v1;
            first_pairs = p1;
        }
        assert_true(v1 == first_visited && p1 == first_pairs);
        for (uint32_t workers : {2u, 3u}) {
            TaskSystem tasks;
            tasks.use_pool(workers);
            const Cloud many = tree_forces(c, 0.5, tasks, &v, &p);
            assert_true(v == v1 && p == p1);
            assert_memory_equal(one.vx.data(), many.vx.data(), 5000 * sizeof(double));
            assert_memory_equal(one.vy.data(), many.vy.data(), 5000 * sizeof(double));
            assert_memory_equal(one.vz.data(), many.vz.data(), 5000 * sizeof(double));
        }
    }
    set_interaction_kernel(Kernel::automatic);
}

// The tree's pairs at Precision::fast (as the simulation sums them): theta
// -> 0 within 2^-14 of each target's sum of lengths of the exact sum; at 0.5
// the error theta's, the fast pairs adding nothing measurable; the same
// forces for 1, 2 and 3 workers.
static void test_tree_fast(void **) {
    for (Kernel k : kernels()) {
        set_interaction_kernel(k);
        for (Shape shape : {uniform, near_and_far}) {
            const uint32_t n = 5000;
            const Cloud c = shaped(n, shape, 13);
            Cloud ref = c;
            ref.add(1.0, 1e-9);
            uint64_t v, p;
            const Cloud all = tree_forces(c, 1e-6, TaskSystem::serial(), &v, &p, nullptr, nullptr,
                                          Precision::fast);
            for (uint32_t i = 0; i < n; ++i) {
                const double e = std::hypot(all.vx[i] - ref.vx[i], all.vy[i] - ref.vy[i],
                                            all.vz[i] - ref.vz[i]);
                assert_true(e <= (0x1p-14 + 1e-6) * (n - 1));
            }
            const Cloud full = tree_forces(c, 0.5, TaskSystem::serial(), &v, &p);
            const Cloud fast = tree_forces(c, 0.5, TaskSystem::serial(), &v, &p, nullptr, nullptr,
                                           Precision::fast);
            const double e_full = norm_rel(full, ref), e_fast = norm_rel(fast, ref);
            print_message("%s, shape %d, theta 0.5: norm-relative error %.6g full, %.6g fast\n",
                          interaction_kernel_name(), shape, e_full, e_fast);
            assert_true(e_fast < 0.01 && std::fabs(e_fast - e_full) < 1e-4);
            for (uint32_t workers : {2u, 3u}) {
                TaskSystem tasks;
                tasks.use_pool(workers);
                const Cloud many = tree_forces(c, 0.5, tasks, &v, &p, nullptr, nullptr, Precision::fast);
                assert_memory_equal(fast.vx.data(), many.vx.data(), n * sizeof(double));
                assert_memory_equal(fast.vy.data(), many.vy.data(), n * sizeof(double));
                assert_memory_equal(fast.vz.data(), many.vz.data(), n * sizeof(double));
            }
        }
    }
    set_interaction_kernel(Kernel::automatic);
}

// A cloud large enough that the build leaves subtrees to tasks (more than
// task_points points, cells of task_min and more below the top), with a
// coincident clump and a far outlier: theta -> 0 is still the exact sum, and
// built and summed on 1, 2 or 3 workers, or built on 3 and summed on 1, the
// forces and the counters are the same bit for bit.
static void test_tree_parallel_build(void **) {
    constexpr uint32_t n = 3 * InteractionTree::task_points / 2;
    Cloud c = shaped(n, uniform, 23);
    for (uint32_t i = 0; i < 2000; ++i) {
        c.x[i] = 0.25;
        c.y[i] = -0.125;
        c.z[i] = 0.5;
    }
    c.x[n - 1] = 1e3;
    Cloud ref = c;
    ref.add(1.0, 1e-9);
    uint64_t v, p;
    assert_true(norm_rel(tree_forces(c, 1e-6, TaskSystem::serial(), &v, &p), ref) < 1e-6);
    uint64_t v1, p1;
    uint32_t subtrees = 0;
    const Cloud one = tree_forces(c, 0.5, TaskSystem::serial(), &v1, &p1, nullptr, &subtrees);
    assert_true(norm_rel(one, ref) < 0.01);
    assert_true(subtrees > 1);  // the build did leave subtrees to tasks
    TaskSystem three;
    three.use_pool(3);
    for (uint32_t workers : {2u, 3u, 0u}) {
        TaskSystem tasks;
        if (workers) tasks.use_pool(workers);
        const Cloud many = workers ? tree_forces(c, 0.5, tasks, &v, &p)
                                   : tree_forces(c, 0.5, TaskSystem::serial(), &v, &p, &three);
        assert_true(v == v1 && p == p1);
        assert_memory_equal(one.vx.data(), many.vx.data(), n * sizeof(double));
        assert_memory_equal(one.vy.data(), many.vy.data(), n * sizeof(double));
        assert_memory_equal(one.vz.data(), many.vz.data(), n * sizeof(double));
    }
}

// A cloud with enough groups that far cells go into the groups' local
// expansions, on both kernels: the same cells expanded, visited and paired
// by both walks, the error against the exact sum small, and every force
// within the bound that the expansions allow (barnes_hut.hpp).
static void test_tree_expansions(void **) {
    constexpr uint32_t n = 20000;
    const Cloud c = shaped(n, uniform, 5);
    Cloud ref = c;
    ref.add(1.0, 1e-9);
    for (double theta : {0.5, 0.3}) {
        uint64_t first[3] = {0, 0, 0};
        for (Kernel k : kernels()) {
            set_interaction_kernel(k);
            InteractionTree tree;
            tree.reserve(n);
            tree.build(c.x.data(), c.y.data(), c.z.data(), n, 1e-9);
            Cloud f = c;
            uint64_t pairs = 0;
            const uint64_t visited = tree.add_forces(1.0, theta, f.vx.data(), f.vy.data(), f.vz.data(), &pairs);
            const uint64_t expanded = tree.expanded_cells();
            assert_true(expanded > 0);
            if (first[0] == 0) {
                first[0] = visited; first[1] = pairs; first[2] = expanded;
            }
            assert_true(visited == first[0] && pairs == first[1] && expanded == first[2]);
            const double e = norm_rel(f, ref);
            print_message("theta %.1f, %s: %llu cells expanded, norm-relative error %.3g\n", theta,
                          k == Kernel::avx512 ? "avx512" : "portable",
                          static_cast<unsigned long long>(expanded), e);
            // Measured: 0.0079 at theta 0.5 (254,000 cells expanded), 0.0030
            // at 0.3 (487,000), on both kernels.
            assert_true(e < (theta == 0.5 ? 0.01 : 0.004));
            const double q = InteractionTree::expansion_ratio(theta);
            const double bound = (n - 1) * (1 + q + q * q / std::sqrt(3.0) + q * q * q / 2) * (1 + 1e-6);
            for (uint32_t i = 0; i < n; ++i)
                assert_true(std::hypot(f.vx[i], f.vy[i], f.vz[i]) <= bound);
        }
    }
    set_interaction_kernel(Kernel::automatic);
}

// The walk in vectors and the walk a cell at a time, both with the AVX-512
// kernel: the same cells listed in the same order, so the same forces bit for
// bit, and the same counters, over clouds with far, near, coincident and
// expanded cells, at thetas that do (1.0, 1.5) and do not (0.3, 0.5) test the
// bounds apart. Where the CPU lacks AVX-512 there is one walk: skipped.
static void test_tree_walks(void **) {
    if (!avx512_kernel_available()) {
        print_message("no AVX-512 here: one walk only\n");
        return;
    }
    set_interaction_kernel(Kernel::avx512);
    for (Shape shape : {uniform, coincident, near_and_far}) {
        const Cloud c = shaped(shape == uniform ? 20000 : 6000, shape, 41);
        for (double theta : {0.3, 0.5, 1.0, 1.5}) {
            uint64_t visited[2], pairs[2], expanded[2];
            Cloud f[2] = {c, c};
            for (int vector = 0; vector < 2; ++vector) {
                InteractionTree::set_vector_walk(vector == 1);
                const auto n = static_cast<uint32_t>(c.x.size());
                InteractionTree tree;
                tree.reserve(n);
                tree.build(c.x.data(), c.y.data(), c.z.data(), n, 1e-9);
                pairs[vector] = 0;
                visited[vector] = tree.add_forces(1.0, theta, f[vector].vx.data(), f[vector].vy.data(),
                                                  f[vector].vz.data(), &pairs[vector]);
                expanded[vector] = tree.expanded_cells();
            }
            assert_true(visited[0] == visited[1] && pairs[0] == pairs[1] && expanded[0] == expanded[1]);
            assert_true(pairs[0] > 0);
            if (shape == uniform && theta == 0.5) assert_true(expanded[0] > 0);
            const size_t bytes = c.x.size() * sizeof(double);
            assert_memory_equal(f[0].vx.data(), f[1].vx.data(), bytes);
            assert_memory_equal(f[0].vy.data(), f[1].vy.data(), bytes);
            assert_memory_equal(f[0].vz.data(), f[1].vz.data(), bytes);
        }
    }
    InteractionTree::set_vector_walk(true);
    set_interaction_kernel(Kernel::automatic);
}

// A deep tree: about 27 points at each of 30 scales 2^-k around one point
// (the cells halve down to 2^-30; the frame resolves 2^-40), walked with every
// cell opened (theta -> 0: the most the walk's stack holds) and at 0.5 on
// both walks: the exact sum to float, and the same forces either way.
static void test_tree_deep(void **) {
    std::mt19937_64 rng(44);
    std::uniform_real_distribution<double> u(-1, 1);
    Cloud c(800);
    for (uint32_t i = 0; i < 800; ++i) {
        const double s = std::ldexp(1.0, -static_cast<int>(i / 27));
        c.x[i] = 0.3 + s * u(rng);
        c.y[i] = -0.1 + s * u(rng);
        c.z[i] = 0.2 + s * u(rng);
    }
    Cloud ref = c;
    ref.add(1.0, 1e-15);
    for (Kernel k : kernels()) {
        set_interaction_kernel(k);
        for (int vector = 0; vector < 2; ++vector) {
            InteractionTree::set_vector_walk(vector == 1);
            for (double theta : {1e-6, 0.5}) {
                InteractionTree tree;
                tree.reserve(800);
                tree.build(c.x.data(), c.y.data(), c.z.data(), 800, 1e-15);
                Cloud f = c;
                uint64_t pairs = 0;
                tree.add_forces(1.0, theta, f.vx.data(), f.vy.data(), f.vz.data(), &pairs);
                for (size_t i = 0; i < 800; ++i)
                    assert_true(std::isfinite(f.vx[i]) && std::isfinite(f.vy[i]) && std::isfinite(f.vz[i]));
                if (theta < 0.1) assert_true(norm_rel(f, ref) < 1e-6);
                else assert_true(norm_rel(f, ref) < 0.02);
            }
        }
    }
    InteractionTree::set_vector_walk(true);
    set_interaction_kernel(Kernel::automatic);
}

// A coincident clump larger than a group (a point emitter): cut into several
// groups, still a finite zero force within it.
static void test_tree_big_clump(void **) {
    Cloud c(1000);
    for (size_t i = 0; i < 1000; ++i) {
        const bool clump = i < 700;
        c.x[i] = clump ? 0.25 : std::sin(static_cast<double>(i)) ;
        c.y[i] = clump ? 0.5 : std::cos(static_cast<double>(i) * 1.3);
        c.z[i] = clump ? -1.0 : std::sin(static_cast<double>(i) * 0.7);
    }
    Cloud ref = c;
    ref.add(1.0, 1e-9);
    uint64_t v, p;
    const Cloud f = tree_forces(c, 0.5, TaskSystem::serial(), &v, &p);
    for (size_t i = 0; i < 1000; ++i) assert_true(std::isfinite(f.vx[i]) && std::isfinite(f.vy[i]));
    assert_true(norm_rel(f, ref) < 0.01);
    // More coincident points than task_points: the root is a leaf that the
    // build never partitions (it copies the input itself), built by a tree
    // that held another cloud before.
    {
        const uint32_t n = InteractionTree::task_points + 100;
        const Cloud other = shaped(n, uniform, 3);
        Cloud same(n);
        for (size_t i = 0; i < n; ++i) {
            same.x[i] = 0.5;
            same.y[i] = -0.25;
            same.z[i] = 2.0;
        }
        InteractionTree tree;
        tree.reserve(n);
        tree.build(other.x.data(), other.y.data(), other.z.data(), n, 1e-9);
        tree.build(same.x.data(), same.y.data(), same.z.data(), n, 1e-9);
        Cloud h = same;
        uint64_t pairs = 0;
        tree.add_forces(1.0, 0.5, h.vx.data(), h.vy.data(), h.vz.data(), &pairs);
        for (size_t i = 0; i < n; ++i) assert_true(h.vx[i] == 0 && h.vy[i] == 0 && h.vz[i] == 0);
        assert_true(pairs == uint64_t{n} * n);
    }
    // A clump of denormal extent (the tree's frame is the kernels' too).
    Cloud pt(5000);
    pt.y[4999] = 1.6676197744079595e-319;
    const Cloud g = tree_forces(pt, 0.5, TaskSystem::serial(), &v, &p);
    for (size_t i = 0; i < 5000; ++i)
        assert_true(std::isfinite(g.vx[i]) && std::isfinite(g.vy[i]) && std::isfinite(g.vz[i]));
}

// The simulation on 1 and 3 workers: the same state bit for bit and the same
// counters, exact and Barnes-Hut.
static void test_simulation_workers(void **) {
    for (double theta : {0.0, 0.5}) {
        uint64_t hash[2];
        Counters counts[2];
        for (int run = 0; run < 2; ++run) {
            Scene s = test::quiet_scene();
            s.params[FLAME_PARAM_EMIT_RATE] = 2000;
            s.params[FLAME_PARAM_EMIT_SIZE] = 0.2;
            s.params[FLAME_PARAM_PARTICLE_LIFETIME] = 1;
            s.params[FLAME_PARAM_BUOYANCY_K] = 1.0;
            s.params[FLAME_PARAM_INTERACTION_K] = 1e-3;
            s.params[FLAME_PARAM_INTERACTION_THETA] = theta;
            Simulation sim(s, 5, 4096);
            TaskSystem tasks;
            if (run) {
                sim.reserve_workers(3);
                tasks.use_pool(3);
                sim.set_tasks(tasks);
            }
            for (int i = 0; i < 24; ++i) sim.step(1.0 / 24);
            hash[run] = sim.state_hash();
            counts[run] = sim.counters();
            // Enough that the exact sum is cut into ranges (interaction.cpp).
            assert_true(sim.particles().count > 1500);
        }
        assert_true(hash[0] == hash[1]);
        assert_true(counts[0].pairs == counts[1].pairs && counts[0].nodes == counts[1].nodes);
        assert_true(counts[0].pairs > 0);
        assert_true((theta > 0) == (counts[0].nodes > 0));
    }
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pair),
        cmocka_unit_test(test_coincident),
        cmocka_unit_test(test_third_law),
        cmocka_unit_test(test_point_source),
        cmocka_unit_test(test_kernels_match_double),
        cmocka_unit_test(test_kernels_fast),
        cmocka_unit_test(test_kernels_split_identical),
        cmocka_unit_test(test_kernels_finite),
        cmocka_unit_test(test_expansion_converges),
        cmocka_unit_test(test_expansion_at_centre),
        cmocka_unit_test(test_expansion_kernels_agree),
        cmocka_unit_test(test_expansion_skips_and_cuts),
        cmocka_unit_test(test_expansion_finite),
        cmocka_unit_test(test_tree_grouped),
        cmocka_unit_test(test_tree_fast),
        cmocka_unit_test(test_tree_expansions),
        cmocka_unit_test(test_tree_walks),
        cmocka_unit_test(test_tree_deep),
        cmocka_unit_test(test_tree_big_clump),
        cmocka_unit_test(test_tree_parallel_build),
        cmocka_unit_test(test_simulation_workers),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
