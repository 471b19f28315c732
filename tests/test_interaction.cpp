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

// ---- Barnes-Hut with grouped lists ------------------------------------------

static Cloud tree_forces(const Cloud &c, double theta, const TaskSystem &tasks, uint64_t *visited,
                         uint64_t *pairs, const TaskSystem *build_tasks = nullptr,
                         uint32_t *subtrees = nullptr) {
    const auto n = static_cast<uint32_t>(c.x.size());
    InteractionTree tree;
    tree.reserve(n);
    tree.reserve_workers(tasks.workers());
    tree.build(c.x.data(), c.y.data(), c.z.data(), n, 1e-9, build_tasks ? *build_tasks : tasks);
    Cloud f = c;
    *pairs = 0;
    *visited = tree.add_forces(1.0, theta, f.vx.data(), f.vy.data(), f.vz.data(), pairs, tasks);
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
        cmocka_unit_test(test_kernels_split_identical),
        cmocka_unit_test(test_kernels_finite),
        cmocka_unit_test(test_tree_grouped),
        cmocka_unit_test(test_tree_big_clump),
        cmocka_unit_test(test_tree_parallel_build),
        cmocka_unit_test(test_simulation_workers),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
