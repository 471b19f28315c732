// The interaction's kernels (issue 7): the exact float sum (AVX-512 and
// portable, 1 and 2 threads) in G pairs/s and its error against the double
// reference; Barnes-Hut at theta 0.5, a full evaluation (tree build and
// forces) from 1e3 to 1e6 particles, its pairs fast (as the simulation sums
// them) and full; the N where Barnes-Hut overtakes the exact sum on two
// threads. Every time is the median of several runs.
//
// The cloud is a Gaussian column, like a flame: height y uniform squared on
// [0, 1] (dense at the base), x and z normal with sigma 0.1 (1 - 0.5 y).
// Prints a table and, on lines starting "csv,", the same figures.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <thread>
#include <vector>

#include "barnes_hut.hpp"
#include "interaction.hpp"
#include "interaction_kernel.hpp"
#include "tasks.hpp"

using namespace flame3d;

namespace {

struct Cloud {
    std::vector<double> x, y, z;
    uint32_t n() const { return static_cast<uint32_t>(x.size()); }
};

Cloud column(uint32_t n, uint64_t seed) {
    std::mt19937_64 rng(seed);
    auto uniform = [&rng] { return (static_cast<double>(rng() >> 11) + 0.5) * 0x1p-53; };
    Cloud c;
    c.x.resize(n); c.y.resize(n); c.z.resize(n);
    for (uint32_t i = 0; i < n; ++i) {
        const double h = uniform();
        const double y = h * h, sigma = 0.1 * (1.0 - 0.5 * y);
        // Box-Muller: two normals from two uniforms.
        const double r = sigma * std::sqrt(-2.0 * std::log(uniform())), a = 6.283185307179586 * uniform();
        c.x[i] = r * std::cos(a);
        c.y[i] = y;
        c.z[i] = r * std::sin(a);
    }
    return c;
}

double seconds() {
    using namespace std::chrono;
    return duration<double>(steady_clock::now().time_since_epoch()).count();
}

// The median of reps timings of f, each after an untimed prep().
template <class P, class F>
double median_time(int reps, P &&prep, F &&f) {
    std::vector<double> t;
    for (int r = 0; r < reps; ++r) {
        prep();
        const double t0 = seconds();
        f();
        t.push_back(seconds() - t0);
    }
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
}
template <class F>
double median_time(int reps, F &&f) {
    return median_time(reps, [] {}, f);
}

struct Forces {
    std::vector<double> x, y, z;
    explicit Forces(uint32_t n) : x(n), y(n), z(n) {}
    void clear() {
        for (auto *v : {&x, &y, &z}) std::fill(v->begin(), v->end(), 0.0);
    }
};

// Norm-relative (|f - g|_2 over all particles / |g|_2) and the largest
// per-particle |f_i - g_i| / |g_i|.
void errors(const Forces &f, const Forces &g, double *norm_rel, double *max_rel) {
    double num = 0, den = 0, mx = 0;
    for (size_t i = 0; i < f.x.size(); ++i) {
        const double d = std::hypot(f.x[i] - g.x[i], f.y[i] - g.y[i], f.z[i] - g.z[i]);
        const double m = std::hypot(g.x[i], g.y[i], g.z[i]);
        num += d * d;
        den += m * m;
        if (m > 0) mx = std::max(mx, d / m);
    }
    *norm_rel = std::sqrt(num / den);
    *max_rel = mx;
}

const TaskSystem &tasks_for(uint32_t threads) {
    static TaskSystem two;
    if (threads == 1) return TaskSystem::serial();
    if (two.workers() != threads) two.use_pool(threads);
    return two;
}

double exact_time(const Cloud &c, uint32_t threads, int reps, Forces *out) {
    ExactInteraction e;
    e.reserve(c.n());
    Forces f(c.n());
    const double t = median_time(reps, [&] { f.clear(); }, [&] {
        e.add(c.x.data(), c.y.data(), c.z.data(), c.n(), 1.0, 1e-9, f.x.data(), f.y.data(),
              f.z.data(), tasks_for(threads));
    });
    if (out) *out = f;
    return t;
}

struct BhTiming {
    double total, build;
};

// precision: the pairs' (fast as the simulation sums them, or full).
BhTiming bh_time(const Cloud &c, double theta, uint32_t threads, int reps, Forces *out,
                 Precision precision = Precision::fast) {
    InteractionTree tree;
    tree.reserve(c.n());
    tree.reserve_workers(threads);
    Forces f(c.n());
    uint64_t pairs = 0;
    BhTiming t;
    const TaskSystem &tasks = tasks_for(threads);
    t.build = median_time(reps, [&] { tree.build(c.x.data(), c.y.data(), c.z.data(), c.n(), 1e-9, tasks); });
    // The forces add to f: zeroed before each run, outside its time.
    t.total = median_time(reps, [&] { f.clear(); }, [&] {
        tree.build(c.x.data(), c.y.data(), c.z.data(), c.n(), 1e-9, tasks);
        tree.add_forces(1.0, theta, f.x.data(), f.y.data(), f.z.data(), &pairs, tasks, precision);
    });
    if (out) *out = f;
    return t;
}

// On a shared machine the second core may be someone else's: the speed-up
// of two busy loops over one, printed with the figures, says whether the
// two-thread ones mean anything (2: a free second core; 1: none).
double second_core_probe() {
    auto spin = [] {
        volatile double s = 0;
        for (int i = 0; i < 100000000; ++i) s = s + 1e-9;
    };
    const double one = median_time(1, spin);
    const double two = median_time(1, [&] {
        std::thread t(spin);
        spin();
        t.join();
    });
    return 2.0 * one / two;
}

int reps_for(double work) { return work > 3e9 ? 3 : 5; }

void exact_section() {
    std::printf("Exact sum, G pairs/s (median of 3-5 runs; n (n - 1) pairs)\n");
    std::printf("%8s %10s %8s %10s\n", "N", "kernel", "threads", "Gpairs/s");
    for (const uint32_t n : {1000u, 10000u, 30000u, 100000u}) {
        const Cloud c = column(n, 1);
        const double pairs = static_cast<double>(n) * (n - 1);
        for (const Kernel k : {Kernel::avx512, Kernel::portable}) {
            set_interaction_kernel(k);
            if (interaction_kernel() != k) continue;  // no AVX-512 here
            if (k == Kernel::portable && n > 30000) continue;  // minutes
            for (const uint32_t threads : {1u, 2u}) {
                const double t = exact_time(c, threads, reps_for(pairs), nullptr);
                std::printf("%8u %10s %8u %10.2f\n", n, interaction_kernel_name(), threads, pairs / t * 1e-9);
                std::printf("csv,exact,%u,%s,%u,%.4g\n", n, interaction_kernel_name(), threads, pairs / t * 1e-9);
            }
        }
    }
    set_interaction_kernel(Kernel::automatic);
}

void error_section() {
    std::printf("\nExact sum against the double reference (k = 1, eps = 1e-9)\n");
    std::printf("%8s %10s %12s %12s\n", "N", "kernel", "norm-rel", "max-rel");
    for (const uint32_t n : {1000u, 10000u, 30000u}) {
        for (const double offset : {0.0, 1e4}) {
            Cloud c = column(n, 2);
            for (double &v : c.x) v += offset;
            Forces ref(n);
            add_interaction_exact(c.x.data(), c.y.data(), c.z.data(), n, 1.0, 1e-9, ref.x.data(),
                                  ref.y.data(), ref.z.data());
            for (const Kernel k : {Kernel::avx512, Kernel::portable}) {
                set_interaction_kernel(k);
                if (interaction_kernel() != k) continue;
                Forces f(n);
                exact_time(c, 2, 1, &f);
                double nr, mr;
                errors(f, ref, &nr, &mr);
                std::printf("%8u %10s %12.3g %12.3g%s\n", n, interaction_kernel_name(), nr, mr,
                            offset > 0 ? "  (cloud at x = 1e4)" : "");
                std::printf("csv,error,%u,%s,%g,%.3g,%.3g\n", n, interaction_kernel_name(), offset, nr, mr);
            }
        }
    }
    set_interaction_kernel(Kernel::automatic);
}

// The float kernel alone at both precisions, one core: 512 targets (a
// Barnes-Hut group) against 4,096 sources (a full near list), uniform in a
// cube of side 0.2 in the kernel's frame, with lo parts as the tree's near
// particles have. G pairs/s, the median of 15 runs of 20 sums.
void pair_kernel_section() {
    std::printf("\nPair kernel alone (%s), one core, 512 targets x 4096 sources, G pairs/s\n",
                interaction_kernel_name());
    const uint32_t nt = 512, ns = 4096;
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(-0.1, 0.1);
    const double lo[3] = {-1, -1, -1}, hi[3] = {1, 1, 1};
    const FloatFrame frame = FloatFrame::of_bounds(lo, hi, 1e-9);
    FloatCloud t, s;
    t.resize(nt + 16);
    s.resize(ns + 16);
    for (uint32_t i = 0; i < nt; ++i) t.set(i, frame, u(rng), u(rng), u(rng));
    for (uint32_t i = 0; i < ns; ++i) s.set(i, frame, u(rng), u(rng), u(rng));
    std::vector<double> o(3 * nt);
    for (const Precision precision : {Precision::full, Precision::fast}) {
        const double sec = median_time(15, [&] {
            for (int r = 0; r < 20; ++r)
                interaction_sum(t.points(0, nt), s.points(0, ns), frame.eps2, o.data(), o.data() + nt,
                                o.data() + 2 * nt, precision);
        });
        const double g = 20.0 * nt * ns / sec * 1e-9;
        const char *name = precision == Precision::fast ? "fast" : "full";
        std::printf("%8s %10.2f\n", name, g);
        std::printf("csv,pair_kernel,%s,%s,%.4g\n", interaction_kernel_name(), name, g);
    }
}

// The pairs at the simulation's precision (fast: 1 / |d| to 2^-14 on
// AVX-512) and at full (to ~1e-7), side by side.
void bh_section() {
    std::printf("\nBarnes-Hut theta 0.5, one full evaluation (build + forces), %s kernel\n",
                interaction_kernel_name());
    std::printf("%8s %8s %6s %10s %10s %12s\n", "N", "threads", "pairs", "total ms", "build ms",
                "norm-rel err");
    for (const uint32_t n : {1000u, 10000u, 100000u, 1000000u}) {
        const Cloud c = column(n, 3);
        Forces ref(n);
        const bool check = n <= 100000;
        if (check) exact_time(c, 2, 1, &ref);
        for (const uint32_t threads : {1u, 2u}) {
            for (const Precision precision : {Precision::fast, Precision::full}) {
                const char *name = precision == Precision::fast ? "fast" : "full";
                Forces f(n);
                const BhTiming t = bh_time(c, 0.5, threads, 5, &f, precision);
                double nr = 0, mr = 0;
                if (check) errors(f, ref, &nr, &mr);
                if (check)
                    std::printf("%8u %8u %6s %10.2f %10.2f %12.4g\n", n, threads, name, t.total * 1e3,
                                t.build * 1e3, nr);
                else
                    std::printf("%8u %8u %6s %10.2f %10.2f %12s\n", n, threads, name, t.total * 1e3,
                                t.build * 1e3, "-");
                std::printf("csv,bh,%u,%u,%s,%.4g,%.4g,%.4g\n", n, threads, name, t.total * 1e3,
                            t.build * 1e3, nr);
            }
        }
    }
}

void crossover_section() {
    std::printf("\nCrossover on 2 threads: exact (%s) against Barnes-Hut theta 0.5\n",
                interaction_kernel_name());
    std::printf("%8s %10s %10s\n", "N", "exact ms", "BH ms");
    uint32_t first = 0;
    for (const uint32_t n : {500u, 1000u, 2000u, 3000u, 5000u, 7000u, 10000u, 20000u}) {
        const Cloud c = column(n, 4);
        const double te = exact_time(c, 2, 5, nullptr);
        const double tb = bh_time(c, 0.5, 2, 5, nullptr).total;
        std::printf("%8u %10.3f %10.3f\n", n, te * 1e3, tb * 1e3);
        std::printf("csv,crossover,%u,%.4g,%.4g\n", n, te * 1e3, tb * 1e3);
        // The crossover: from here on Barnes-Hut stays faster (a single
        // faster size below a slower one is noise around the crossing).
        if (tb >= te) first = 0;
        else if (!first) first = n;
    }
    std::printf("Barnes-Hut faster from N = %u on (of those tried)\n", first);
    std::printf("csv,crossover_n,%u\n", first);
}

}  // namespace

int main() {
    std::printf("interaction kernel in use: %s\n", interaction_kernel_name());
    const double before = second_core_probe();
    std::printf("second core probe: two threads do %.2fx the work of one\n\n", before);
    exact_section();
    error_section();
    pair_kernel_section();
    bh_section();
    crossover_section();
    const double after = second_core_probe();
    std::printf("\nsecond core probe at the end: %.2fx\n", after);
    std::printf("csv,probe,%.3g,%.3g\n", before, after);
    return 0;
}
