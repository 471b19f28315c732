// make bench: the cost of each part of a step as the work grows (issue 7,
// docs/performance.md). A flame of N live particles, N = 10^2 .. 10^6 (the
// candle's emitter and vortices, its emission scaled to N), is stepped by
// 1/24 s with one effect at a time; the part's cost is that step's time less
// the time of a step with no effect (births, the update, deaths: "update").
// The render is one 512 x 512 flame_render_rgba of the same flame. Euler, so
// that a step is one force evaluation. Medians over repetitions; 1 and 2
// threads side by side (a flame of each, their operations alternating, so
// that both meet the same spells of a noisy host). Then the whole candle
// pipeline (RK2, every effect,
// exact interaction up to 10^4 and Barnes-Hut above) on 1 and 2 threads:
// the speed-up, and the state hashes, which must be equal; and the same for
// the step alone of scenes of light terms only (births, buoyancy, wind, the
// vortices). Last, a frame's work a frame apart, as a game calls it: each
// timed operation after 5 ms idle, by which time the pool's threads have
// gone to sleep, with what waking a sleeping thread costs here on its own
// (wake_up_us). And what two threads can do at best with a light pass on
// this machine, whatever the library (light_pass_floor). And the spread of
// steps in a row: median, 95th percentile, slowest, mean (--spread alone).
//
//   bench_scaling [--csv FILE] [--exact-max N] [--quick] [--light] [--paced] [--spread]
//
// The CSV has one line a measurement: part,threads,n,ms.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "flame3d.h"
#include "timing.hpp"

namespace {

using bench::median;
using bench::now_ms;

void require(flame_result r, const flame_t *f, const char *what) {
    if (r == FLAME_OK) return;
    std::fprintf(stderr, "bench_scaling: %s: %s\n", what, flame_last_error(f));
    std::exit(1);
}

constexpr double lifetime = 10.0 / 24.0;  // the candle's
constexpr double dt = 1.0 / 24.0;

// The candle, N particles alive: emission N / lifetime on a wider grid, no
// lifetime jitter unless asked (N stays put), Euler.
std::string scene_for(uint64_t n, int integrator, double theta, double jitter = 0.0) {
    char text[1024];
    std::snprintf(text, sizeof text,
                  "base = \"candle\"\n"
                  "[params]\n"
                  "emit.rate = %.17g\n"
                  "emit.grid = 200\n"
                  "emit.size = 0.6\n"
                  "particle.lifetime_jitter = %.17g\n"
                  "sim.integrator = %d\n"
                  "interaction.theta = %.17g\n"
                  "interaction.k = %.17g\n",
                  static_cast<double>(n) / lifetime, jitter, integrator, theta,
                  // The spreading of the flame is the candle's at any N.
                  1.5e-3 * 80.0 / static_cast<double>(n));
    return text;
}

flame_t *full_flame(uint64_t n, int integrator, double theta, uint32_t threads, double jitter = 0.0) {
    const std::string text = scene_for(n, integrator, theta, jitter);
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.scene_text = text.c_str();
    cfg.max_particles = static_cast<uint32_t>(n + n / 8 + 64);
    flame_t *f = nullptr;
    require(flame_create(&cfg, &f), nullptr, "flame_create");
    require(flame_set_threads(f, threads), f, "flame_set_threads");
    // Fill with the cheap effects only, then the flame is at its steady N;
    // as long again, so that the store's window of live particles has moved
    // through its storage once (src/particles.hpp) and met every page of it
    // (this machine's page faults cost about 10 us a page: timed after a
    // fill of one lifetime, a flame of 10^6 with buoyancy took 25 ms a step,
    // 14 after two).
    uint32_t all;
    require(flame_get_effects(f, &all), f, "get_effects");
    require(flame_set_effects(f, FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_TEMPERATURE_FADE), f, "effects");
    for (double t = 0; t < 2 * lifetime * (1.05 + jitter / 2); t += dt) require(flame_step(f, dt), f, "fill");
    require(flame_set_effects(f, all), f, "effects");
    return f;
}

// What a cache line costs to move between two threads: one line passed
// back and forth 200,000 times, each thread waiting for the other's write;
// ns a round trip (two moves), the best of 5. A pass over particles whose
// lines the other thread wrote last waits this long for each line it has
// to fetch (several at once where the loads are independent).
double line_round_trip_ns() {
    alignas(64) std::atomic<uint32_t> line{0};
    constexpr uint32_t trips = 200000;
    double best = 1e30;
    for (int run = 0; run < 5; ++run) {
        line.store(0);
        std::thread other([&line] {
            for (uint32_t i = 0; i < trips; ++i) {
                while (line.load(std::memory_order_acquire) != 2 * i + 1) {}
                line.store(2 * i + 2, std::memory_order_release);
            }
        });
        const double t0 = now_ms();
        for (uint32_t i = 0; i < trips; ++i) {
            line.store(2 * i + 1, std::memory_order_release);
            while (line.load(std::memory_order_acquire) != 2 * i + 2) {}
        }
        best = std::min(best, (now_ms() - t0) * 1e6 / trips);
        other.join();
    }
    return best;
}

// What waking a thread asleep on a condition variable costs after the
// caller has slept `idle_us` (a frame's other work): the notify call's time,
// and how long after the call began the thread ran; medians of 101, us.
struct Wake {
    double call, ran;
};
Wake wake_up_us(int idle_us) {
    std::mutex m;
    std::condition_variable cv;
    bool go = false, quit = false;
    std::atomic<double> ran{0.0};
    std::thread sleeper([&] {
        std::unique_lock<std::mutex> lock(m);
        for (;;) {
            cv.wait(lock, [&] { return go || quit; });
            if (quit) return;
            go = false;
            ran.store(now_ms());
        }
    });
    std::vector<double> call, woke;
    for (int r = 0; r < 101; ++r) {
        std::this_thread::sleep_for(std::chrono::microseconds(idle_us));
        ran.store(0.0);
        const double t0 = now_ms();
        {
            std::lock_guard<std::mutex> lock(m);
            go = true;
        }
        cv.notify_one();
        call.push_back((now_ms() - t0) * 1e3);
        while (ran.load() == 0.0) {}
        woke.push_back((ran.load() - t0) * 1e3);
    }
    {
        std::lock_guard<std::mutex> lock(m);
        quit = true;
    }
    cv.notify_one();
    sleeper.join();
    return {median(call), median(woke)};
}

// The best two threads can do with a light pass here, whatever the library:
// 8 columns of n doubles, x = 0.999 x + p, each thread always given the same
// part (so no part changes core), dispatched through one spinning flag a
// pass; one thread and each split on copies of their own, alternating. Split
// three ways: each thread half of every column (as the library splits its
// passes), the halves 4 KB apart in memory, and each thread whole columns
// (half the columns). Median us a pass: one thread, then the three splits.
struct PassFloor {
    double one, halves, apart, columns;
};
PassFloor light_pass_floor(uint32_t n) {
    constexpr int cols = 8, reps = 2001;
    constexpr uint32_t gap = 512;  // doubles: 4 KB
    std::vector<std::vector<double>> data[4];
    for (auto &d : data) d.assign(cols, std::vector<double>(n + gap, 1.0));
    auto pass = [](std::vector<std::vector<double>> &c, int c0, int c1, uint32_t lo, uint32_t hi, double p) {
        for (int k = c0; k < c1; ++k) {
            double *x = c[k].data();
            for (uint32_t i = lo; i < hi; ++i) x[i] = x[i] * 0.999 + p;
        }
    };
    struct Part {
        int c0, c1;
        uint32_t lo, hi;
    };
    alignas(64) std::atomic<uint64_t> go{0};
    alignas(64) std::atomic<uint64_t> done{0};
    Part theirs{0, 0, 0, 0};
    std::vector<std::vector<double>> *shared = &data[1];
    std::thread other([&] {
        for (uint64_t seen = 0;;) {
            uint64_t g;
            while ((g = go.load(std::memory_order_acquire)) == seen) {}
            if (g == ~uint64_t{0}) return;
            seen = g;
            pass(*shared, theirs.c0, theirs.c1, theirs.lo, theirs.hi, static_cast<double>(g & 7));
            done.store(g, std::memory_order_release);
        }
    });
    uint64_t g = 0;
    auto two = [&](std::vector<std::vector<double>> &d, Part mine, Part other_part) {
        theirs = other_part;
        shared = &d;
        go.store(++g, std::memory_order_release);
        pass(d, mine.c0, mine.c1, mine.lo, mine.hi, static_cast<double>(g & 7));
        while (done.load(std::memory_order_acquire) != g) {}
    };
    const uint32_t h = n / 2;
    std::vector<double> t[4];
    for (int r = 0; r < reps; ++r) {
        double t0 = now_ms();
        pass(data[0], 0, cols, 0, n, r & 7);
        t[0].push_back(now_ms() - t0);
        t0 = now_ms();
        two(data[1], {0, cols, 0, h}, {0, cols, h, n});
        t[1].push_back(now_ms() - t0);
        t0 = now_ms();
        two(data[2], {0, cols, 0, h}, {0, cols, h + gap, n + gap});
        t[2].push_back(now_ms() - t0);
        t0 = now_ms();
        two(data[3], {0, cols / 2, 0, n}, {cols / 2, cols, 0, n});
        t[3].push_back(now_ms() - t0);
    }
    go.store(~uint64_t{0}, std::memory_order_release);
    other.join();
    return {median(t[0]) * 1e3, median(t[1]) * 1e3, median(t[2]) * 1e3, median(t[3]) * 1e3};
}

// This process's memory in KB (Linux): the resident part ("VmRSS") or all
// it has mapped ("VmSize"); 0 where unknown.
long status_kb(const char *key) {
    FILE *f = std::fopen("/proc/self/status", "r");
    if (!f) return 0;
    char line[256];
    long v = 0;
    const size_t n = std::strlen(key);
    while (std::fgets(line, sizeof line, f))
        if (!std::strncmp(line, key, n) && line[n] == ':') std::sscanf(line + n + 1, "%ld", &v);
    std::fclose(f);
    return v;
}
long rss_kb() { return status_kb("VmRSS"); }
long mapped_kb() { return status_kb("VmSize"); }

// What a flame reserves and what it writes: the memory flame_create maps at
// 2^20 particles of capacity, and what a second worker adds (its scratch, and
// the pool thread's stack; the render writes the worker's planes when it
// first uses them); then a candle at the
// default capacity: flame_create's time (median of 21), and the resident
// memory it adds when created, after 100 steps and after a 512 x 512 render.
void memory_section(FILE *csv) {
    long before = mapped_kb();
    const long rss_before = rss_kb();
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.max_particles = 1u << 20;
    flame_t *f = nullptr;
    require(flame_create(&cfg, &f), nullptr, "flame_create");
    const long created = mapped_kb(), rss_created = rss_kb();
    require(flame_set_threads(f, 2), f, "flame_set_threads");
    const long two = mapped_kb();
    flame_destroy(f);
    const double per = static_cast<double>(created - before) * 1024.0 / static_cast<double>(1u << 20);
    std::printf("memory: %.0f bytes a particle of capacity reserved (flame_create at 2^20; %ld KB of it "
                "resident), %ld KB more mapped for a second worker (its thread's stack included)\n", per, rss_created - rss_before,
                two - created);
    std::vector<double> ms;
    std::vector<flame_t *> candles(21, nullptr);
    flame_config_init(&cfg);
    cfg.preset = "candle";
    before = rss_kb();
    for (flame_t *&c : candles) {
        const double t0 = now_ms();
        require(flame_create(&cfg, &c), nullptr, "flame_create");
        ms.push_back(now_ms() - t0);
    }
    const long made = rss_kb();
    for (flame_t *c : candles)
        for (int s = 0; s < 100; ++s) require(flame_step(c, dt), c, "flame_step");
    const long stepped = rss_kb();
    std::vector<uint8_t> image(512 * 512 * 4);
    flame_camera cam;
    require(flame_default_camera(candles[0], 1.0f, &cam), candles[0], "camera");
    // The image once first, so that its own pages are not counted.
    require(flame_render_rgba(candles[0], &cam, image.data(), 512, 512, 512 * 4), candles[0], "render");
    const long image_in = rss_kb();
    for (size_t i = 1; i < candles.size(); ++i)
        require(flame_render_rgba(candles[i], &cam, image.data(), 512, 512, 512 * 4), candles[i], "render");
    const long rendered = rss_kb();
    for (flame_t *c : candles) flame_destroy(c);
    const double n = static_cast<double>(candles.size());
    const double create_ms = median(ms), kb_made = static_cast<double>(made - before) / n,
                 kb_stepped = static_cast<double>(stepped - before) / n,
                 kb_rendered = kb_stepped + static_cast<double>(rendered - image_in) / (n - 1);
    std::printf("candle at the default capacity (16,384): flame_create %.2f ms (median of %zu); resident "
                "%.0f KB a flame when created, %.0f KB after 100 steps, %.0f KB after a 512 x 512 render\n\n",
                create_ms, candles.size(), kb_made, kb_stepped, kb_rendered);
    if (csv) {
        std::fprintf(csv, "memory_bytes_per_particle,1,%u,%.1f\n", 1u << 20, per);
        std::fprintf(csv, "memory_kb_resident_created,1,%u,%ld\n", 1u << 20, rss_created - rss_before);
        std::fprintf(csv, "memory_kb_second_worker,2,%u,%ld\n", 1u << 20, two - created);
        std::fprintf(csv, "candle_create_ms,1,16384,%.3f\n", create_ms);
        std::fprintf(csv, "candle_kb_created,1,16384,%.0f\n", kb_made);
        std::fprintf(csv, "candle_kb_stepped,1,16384,%.0f\n", kb_stepped);
        std::fprintf(csv, "candle_kb_rendered,1,16384,%.0f\n", kb_rendered);
    }
}

int reps_for(uint64_t n, double quick) {
    const int r = n <= 1000 ? 101 : n <= 10000 ? 31 : n <= 100000 ? 9 : 3;
    return std::max(1, static_cast<int>(r * quick));
}

// One thread against two, side by side: a flame of each, their timed
// operations alternating (which one goes first alternating too), so that both
// meet the same spells of a noisy host; the median of each. One operation of
// each first, untimed: the first use of a part writes its scratch for the
// first time (src/buffer.hpp: reserved, not yet written), and this machine's
// page faults cost about 10 us a page. With idle_ms > 0 (time_paced), each
// timed turn comes after the calling thread has slept that long, a frame's
// other work: the pool's threads stop spinning after a few hundred
// microseconds and sleep, so each turn meets them asleep. A turn is `burst`
// operations in a row, of which the second half are timed when burst > 1 (a
// tool's loop after a pause).
template <class Op>
void time_side_by_side(flame_t *const f[3], int reps, Op op, double ms[3], int idle_ms = 0, int burst = 1) {
    op(f[1]);
    op(f[2]);
    std::vector<double> t[3];
    for (int r = 0; r < reps; ++r)
        for (int j = 0; j < 2; ++j) {
            const uint32_t threads = (r + j) % 2 ? 2 : 1;
            if (idle_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(idle_ms));
            for (int b = 0; b < burst; ++b) {
                const double t0 = now_ms();
                op(f[threads]);
                if (b >= burst / 2) t[threads].push_back(now_ms() - t0);
            }
        }
    for (int k = 1; k <= 2; ++k) ms[k] = median(t[k]);
}

template <class Op>
void time_paced(flame_t *const f[3], int reps, Op op, double ms[3], int burst = 1) {
    time_side_by_side(f, reps, op, ms, 5, burst);
}

struct Part {
    const char *name;
    uint32_t effects;  // stepped with these; -1: the render
    double theta;
};

}  // namespace

int main(int argc, char **argv) {
    const char *csv_path = nullptr;
    uint64_t exact_max = 100000;
    double quick = 1.0;
    bool light_only = false;  // only the scenes of light terms
    bool paced_only = false;  // only the frames a frame apart
    bool spread_only = false; // only the spread of steps in a row
    uint64_t light_n = 0;     // the light scenes at this N alone (0: 10^4, 10^5, 10^6)
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--csv") && i + 1 < argc) csv_path = argv[++i];
        else if (!std::strcmp(argv[i], "--exact-max") && i + 1 < argc) exact_max = std::strtoull(argv[++i], nullptr, 10);
        else if (!std::strcmp(argv[i], "--quick")) quick = 0.2;
        else if (!std::strcmp(argv[i], "--light")) light_only = true;
        else if (!std::strcmp(argv[i], "--paced")) paced_only = true;
        else if (!std::strcmp(argv[i], "--spread")) spread_only = true;
        else if (!std::strcmp(argv[i], "--light-n") && i + 1 < argc) {
            light_only = true;
            light_n = std::strtoull(argv[++i], nullptr, 10);
        } else {
            std::fprintf(stderr, "usage: bench_scaling [--csv FILE] [--exact-max N] [--quick] [--light] "
                                 "[--light-n N] [--paced] [--spread]\n");
            return 2;
        }
    }
    FILE *csv = csv_path ? std::fopen(csv_path, "w") : nullptr;
    if (csv_path && !csv) {
        std::perror(csv_path);
        return 1;
    }
    if (csv) std::fprintf(csv, "part,threads,n,ms\n");
    std::vector<uint8_t> image(512 * 512 * 4);
    if (!light_only && !paced_only && !spread_only) {
        memory_section(csv);

        const Part parts[] = {
            {"update", 0, 0.0},
            {"vortices", FLAME_EFFECT_RANDOM_VORTICES | FLAME_EFFECT_FIXED_VORTICES, 0.0},
            {"buoyancy", FLAME_EFFECT_BUOYANCY, 0.0},
            {"interaction_exact", FLAME_EFFECT_INTERACTION, 0.0},
            {"interaction_bh", FLAME_EFFECT_INTERACTION, 0.5},
            {"render_512", 0xffffffffu, 0.0},
        };
        const uint64_t sizes[] = {100, 1000, 10000, 100000, 1000000};
        std::printf("time per step of 1/24 s (ms, median), Euler, by part; a part is its step less "
                    "'update'\n");
        std::printf("%-18s %8s %12s %12s %8s\n", "part", "N", "1 thread", "2 threads", "ratio");
        // (log N, log ms) of each part on one thread, N >= 10^3 (below, fixed
        // costs hide the growth): the slope of a least-squares line.
        std::vector<std::vector<std::pair<double, double>>> points(sizeof parts / sizeof parts[0]);
        for (uint64_t n : sizes) {
            double update_ms[3] = {0, 0, 0};
            for (const Part &p : parts) {
                if (!std::strcmp(p.name, "interaction_exact") && n > exact_max) continue;
                double ms[3] = {0, 0, 0};
                flame_t *f[3] = {nullptr, full_flame(n, 0, p.theta, 1), full_flame(n, 0, p.theta, 2)};
                flame_camera cam;
                require(flame_default_camera(f[1], 1.0f, &cam), f[1], "camera");
                for (int k = 1; k <= 2; ++k)
                    if (p.effects != 0xffffffffu) require(flame_set_effects(f[k], p.effects), f[k], "effects");
                time_side_by_side(f, reps_for(n, quick), [&](flame_t *g) {
                    if (p.effects == 0xffffffffu)
                        require(flame_render_rgba(g, &cam, image.data(), 512, 512, 512 * 4), g, "render");
                    else
                        require(flame_step(g, dt), g, "step");
                }, ms);
                for (int k = 1; k <= 2; ++k) flame_destroy(f[k]);
                if (p.effects == 0) {
                    update_ms[1] = ms[1];
                    update_ms[2] = ms[2];
                }
                // A part's step can time below 'update''s when the part is far
                // smaller than the noise: that difference is said to be noise,
                // not printed as 0, and left out of the CSV (and so the plot).
                double part[3] = {0, ms[1], ms[2]};
                if (p.effects != 0 && p.effects != 0xffffffffu)
                    for (int k = 1; k <= 2; ++k) part[k] = ms[k] - update_ms[k];
                char col[3][32];
                for (int k = 1; k <= 2; ++k) {
                    if (part[k] > 0) std::snprintf(col[k], sizeof col[k], "%12.4f", part[k]);
                    else std::snprintf(col[k], sizeof col[k], "%12s", "noise");
                }
                if (part[1] > 0 && part[2] > 0) std::snprintf(col[0], sizeof col[0], "%8.2f", part[1] / part[2]);
                else std::snprintf(col[0], sizeof col[0], "%8s", "-");
                std::printf("%-18s %8llu %s %s %s\n", p.name, static_cast<unsigned long long>(n), col[1],
                            col[2], col[0]);
                std::fflush(stdout);
                for (int k = 1; k <= 2; ++k)
                    if (csv && part[k] > 0)
                        std::fprintf(csv, "%s,%d,%llu,%.6f\n", p.name, k, static_cast<unsigned long long>(n), part[k]);
                if (n >= 1000 && part[1] > 0)
                    points[&p - parts].push_back({std::log(static_cast<double>(n)), std::log(part[1])});
            }
        }
        std::printf("\nslope of log(time) against log(N), N >= 10^3, one thread "
                    "(1: O(N), 2: O(N^2); O(N log N) fits a little above 1)\n");
        for (size_t i = 0; i < points.size(); ++i) {
            const auto &pt = points[i];
            if (pt.size() < 2) continue;
            double mx = 0, my = 0;
            for (const auto &q : pt) { mx += q.first; my += q.second; }
            mx /= static_cast<double>(pt.size());
            my /= static_cast<double>(pt.size());
            double sxy = 0, sxx = 0;
            for (const auto &q : pt) {
                sxy += (q.first - mx) * (q.second - my);
                sxx += (q.first - mx) * (q.first - mx);
            }
            std::printf("%-18s %6.2f  (%zu sizes)\n", parts[i].name, sxy / sxx, pt.size());
            if (csv) std::fprintf(csv, "slope_%s,1,0,%.4f\n", parts[i].name, sxy / sxx);
        }

        // The whole pipeline of the candle at N, step + 512 x 512 render.
        std::printf("\nthe candle's pipeline at N (RK2, every effect; exact interaction to 10^4, "
                    "Barnes-Hut theta 0.5 above), step + 512x512 render, ms\n");
        std::printf("%8s %12s %12s %8s %s\n", "N", "1 thread", "2 threads", "speed-up", "hashes");
        for (uint64_t n : {uint64_t{10000}, uint64_t{100000}, uint64_t{1000000}}) {
            double ms[3] = {0, 0, 0};
            uint64_t hash[3] = {0, 0, 0};
            const double theta = n <= 10000 ? 0.0 : 0.5;
            flame_t *f[3] = {nullptr, full_flame(n, 1, theta, 1), full_flame(n, 1, theta, 2)};
            flame_camera cam;
            require(flame_default_camera(f[1], 1.0f, &cam), f[1], "camera");
            // Both flames take the same steps, so their states must hash alike.
            time_side_by_side(f, std::max(7, reps_for(n, quick) / 2), [&](flame_t *g) {
                require(flame_step(g, dt), g, "step");
                require(flame_render_rgba(g, &cam, image.data(), 512, 512, 512 * 4), g, "render");
            }, ms);
            for (int k = 1; k <= 2; ++k) {
                require(flame_state_hash(f[k], &hash[k]), f[k], "hash");
                flame_destroy(f[k]);
            }
            std::printf("%8llu %12.3f %12.3f %8.2f %s\n", static_cast<unsigned long long>(n), ms[1], ms[2],
                        ms[1] / ms[2], hash[1] == hash[2] ? "equal" : "DIFFER");
            if (csv)
                for (int k = 1; k <= 2; ++k)
                    std::fprintf(csv, "pipeline,%d,%llu,%.6f\n", k, static_cast<unsigned long long>(n), ms[k]);
            if (hash[1] != hash[2]) return 1;
        }

    }
    // Scenes of light terms only, the step alone (what a host that draws
    // through flame_build_mesh, or not at all, pays): Euler, lifetimes
    // jittered by half (deaths scattered among the oldest, the store's
    // harder case) and not.
    struct Light {
        const char *name;
        uint32_t effects;
    };
    const Light lights[] = {
        {"births, update, deaths", 0},
        {"+ buoyancy", FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_TEMPERATURE_FADE},
        {"+ buoyancy + wind", FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_TEMPERATURE_FADE | FLAME_EFFECT_WIND},
        {"+ vortices", FLAME_EFFECT_RANDOM_VORTICES | FLAME_EFFECT_FIXED_VORTICES},
    };
    if (!paced_only && !spread_only) {
    std::printf("\na cache line between two threads: %.0f ns a round trip\n", line_round_trip_ns());
    for (uint32_t n : {10000u, 100000u}) {
        const PassFloor pf = light_pass_floor(n);
        std::printf("an ideal light pass, 8 columns of %u doubles, us: one thread %.2f; two threads, each "
                    "half of every column %.2f (%.2fx), the halves 4 KB apart %.2f (%.2fx), each half "
                    "the columns %.2f (%.2fx)\n",
                    n, pf.one, pf.halves, pf.one / pf.halves, pf.apart, pf.one / pf.apart, pf.columns,
                    pf.one / pf.columns);
        if (csv) {
            std::fprintf(csv, "pass_floor_one,1,%u,%.6f\n", n, pf.one / 1e3);
            std::fprintf(csv, "pass_floor_halves,2,%u,%.6f\n", n, pf.halves / 1e3);
            std::fprintf(csv, "pass_floor_apart,2,%u,%.6f\n", n, pf.apart / 1e3);
            std::fprintf(csv, "pass_floor_columns,2,%u,%.6f\n", n, pf.columns / 1e3);
        }
    }
    std::printf("\nscenes of light terms, one step (Euler; 4 in a row, the last 2 timed), ms\n");
    std::printf("%-24s %6s %8s %12s %12s %8s %s\n", "effects", "jitter", "N", "1 thread", "2 threads",
                "speed-up", "hashes");
    for (const Light &l : lights)
        for (double jitter : {0.5, 0.0})
            for (uint64_t n : {uint64_t{10000}, uint64_t{100000}, uint64_t{1000000}}) {
                if (light_n != 0 && n != light_n) continue;
                double ms[3] = {0, 0, 0};
                uint64_t hash[3] = {0, 0, 0};
                flame_t *f[3] = {nullptr, full_flame(n, 0, 0.0, 1, jitter), full_flame(n, 0, 0.0, 2, jitter)};
                for (int k = 1; k <= 2; ++k) require(flame_set_effects(f[k], l.effects), f[k], "effects");
                // Four steps of a flame in a row, the last two timed, the
                // flames on one and two threads taking turns: a loop of
                // steps, whose pool threads do not fall asleep while the other
                // flame steps (a step of 10^4 with the vortices on one thread
                // is about the pool's spin; a frame apart is its own section).
                const int reps = std::max(1, static_cast<int>((n <= 10000 ? 151 : n <= 100000 ? 51 : 11) * quick));
                time_side_by_side(f, reps, [&](flame_t *g) { require(flame_step(g, dt), g, "step"); }, ms, 0, 4);
                for (int k = 1; k <= 2; ++k) {
                    require(flame_state_hash(f[k], &hash[k]), f[k], "hash");
                    flame_destroy(f[k]);
                }
                std::printf("%-24s %6.1f %8llu %12.4f %12.4f %8.2f %s\n", l.name, jitter,
                            static_cast<unsigned long long>(n), ms[1], ms[2], ms[1] / ms[2],
                            hash[1] == hash[2] ? "equal" : "DIFFER");
                std::fflush(stdout);
                if (csv)
                    for (int k = 1; k <= 2; ++k)
                        std::fprintf(csv, "light_%u_j%.0f,%d,%llu,%.6f\n", l.effects, jitter * 10, k,
                                     static_cast<unsigned long long>(n), ms[k]);
                if (hash[1] != hash[2]) return 1;
            }
    }
    if (spread_only || (!light_only && !paced_only)) {
        // Steps in a row, each timed: how far the slowest are from the
        // median (the step that moves the store's columns back to the front
        // of their storage, once a lifetime, src/particles.hpp), for a game
        // near its frame budget. Ten lifetimes of fill first, so that the
        // storage's pages have been met.
        // Buoyancy, and births, update and deaths alone (no force: the
        // store's moves are the whole step).
        std::printf("\nsteps in a row (Euler, %d timed after a fill of ten lifetimes), ms\n", 120);
        std::printf("%-10s %6s %8s %8s %10s %10s %10s %10s\n", "effects", "jitter", "N", "threads", "median",
                    "95th pct", "max", "mean");
        for (int force = 1; force >= 0; --force)
        for (uint64_t n : {uint64_t{100000}, uint64_t{1000000}})
            for (double jitter : {0.5, 0.0})
                for (uint32_t threads : {1u, 2u}) {
                    flame_t *g = full_flame(n, 0, 0.0, threads, jitter);
                    require(flame_set_effects(g, force ? FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_TEMPERATURE_FADE : 0u), g,
                            "effects");
                    for (int k = 0; k < 80; ++k) require(flame_step(g, dt), g, "fill");
                    std::vector<double> t;
                    for (int k = 0; k < 120; ++k) {
                        const double t0 = now_ms();
                        require(flame_step(g, dt), g, "step");
                        t.push_back(now_ms() - t0);
                    }
                    flame_destroy(g);
                    double mean = 0.0;
                    for (double v : t) mean += v;
                    mean /= static_cast<double>(t.size());
                    std::vector<double> sorted = t;
                    std::sort(sorted.begin(), sorted.end());
                    const double p95 = sorted[sorted.size() * 95 / 100], mx = sorted.back();
                    std::printf("%-10s %6.1f %8llu %8u %10.4f %10.4f %10.4f %10.4f\n", force ? "buoyancy" : "none",
                                jitter, static_cast<unsigned long long>(n), threads, median(t), p95, mx, mean);
                    std::fflush(stdout);
                    if (csv) {
                        const unsigned j = static_cast<unsigned>(jitter * 10);
                        const unsigned long long nn = static_cast<unsigned long long>(n);
                        const char *what = force ? "spread" : "spread_none";
                        std::fprintf(csv, "%s_median_j%u,%u,%llu,%.6f\n", what, j, threads, nn, median(t));
                        std::fprintf(csv, "%s_p95_j%u,%u,%llu,%.6f\n", what, j, threads, nn, p95);
                        std::fprintf(csv, "%s_max_j%u,%u,%llu,%.6f\n", what, j, threads, nn, mx);
                        std::fprintf(csv, "%s_mean_j%u,%u,%llu,%.6f\n", what, j, threads, nn, mean);
                    }
                }
    }
    if (!light_only && !spread_only) {
        // A frame a frame apart: the candle preset's step + 512 x 512 render
        // (about 80 particles), the candle's pipeline at 10^4, and light
        // scenes' steps, each after 5 ms idle.
        const Wake wk = wake_up_us(5000);
        std::printf("\na thread asleep on a condition variable, woken after 5 ms idle: the notify %.1f us, "
                    "the thread running %.1f us after it began\n", wk.call, wk.ran);
        if (csv) {
            std::fprintf(csv, "wake_notify_us,1,0,%.3f\n", wk.call);
            std::fprintf(csv, "wake_ran_us,1,0,%.3f\n", wk.ran);
        }
        std::printf("\na frame apart (each after 5 ms idle: the pool's threads asleep, unless they spin longer), ms\n");
        std::printf("%-32s %8s %12s %12s %8s %s\n", "operation", "N", "1 thread", "2 threads", "speed-up",
                    "hashes");
        struct Paced {
            const char *name;
            uint64_t n;        // 0: the candle preset
            int integrator;
            uint32_t effects;  // -1: all the scene's
            double jitter;
            bool render;
            int burst = 1;  // operations in a row after each idle
            double spin = -1.0;  // >= 0: flame_set_thread_spin, seconds
        };
        const Paced paced[] = {
            {"candle preset, step + render", 0, 1, 0xffffffffu, 0.0, true},
            {"pipeline, step + render", 10000, 1, 0xffffffffu, 0.0, true},
            {"births, update, deaths (j 0.5)", 10000, 0, 0, 0.5, false},
            {"births, update, deaths (j 0.5)", 100000, 0, 0, 0.5, false},
            {"+ buoyancy (j 0.5)", 10000, 0, FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_TEMPERATURE_FADE, 0.5, false},
            {"+ buoyancy (j 0.5)", 100000, 0, FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_TEMPERATURE_FADE, 0.5, false},
            {"+ vortices (j 0.5)", 10000, 0, FLAME_EFFECT_RANDOM_VORTICES | FLAME_EFFECT_FIXED_VORTICES, 0.5, false},
            {"+ vortices (j 0.5)", 100000, 0, FLAME_EFFECT_RANDOM_VORTICES | FLAME_EFFECT_FIXED_VORTICES, 0.5, false},
            // A tool's loop after a pause: 400 steps in a row, the last 200 timed.
            {"+ buoyancy, 400 in a row", 10000, 0, FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_TEMPERATURE_FADE, 0.0, false, 400},
            // The pool's threads spinning 20 ms for the next job
            // (flame_set_thread_spin): longer than the 5 ms idle plus the other
            // flame's turn, so that they never sleep between frames.
            {"candle preset, spin 20 ms", 0, 1, 0xffffffffu, 0.0, true, 1, 0.02},
            {"+ buoyancy (j 0.5), spin 20 ms", 10000, 0, FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_TEMPERATURE_FADE, 0.5, false, 1, 0.02},
            {"+ buoyancy (j 0.5), spin 20 ms", 100000, 0, FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_TEMPERATURE_FADE, 0.5, false, 1, 0.02},
            {"+ vortices (j 0.5), spin 20 ms", 10000, 0, FLAME_EFFECT_RANDOM_VORTICES | FLAME_EFFECT_FIXED_VORTICES, 0.5, false, 1, 0.02},
            {"+ vortices (j 0.5), spin 20 ms", 100000, 0, FLAME_EFFECT_RANDOM_VORTICES | FLAME_EFFECT_FIXED_VORTICES, 0.5, false, 1, 0.02},
        };
        for (const Paced &p : paced) {
            double ms[3] = {0, 0, 0};
            uint64_t hash[3] = {0, 0, 0};
            flame_t *f[3] = {nullptr, nullptr, nullptr};
            for (uint32_t k = 1; k <= 2; ++k) {
                if (p.n == 0) {
                    flame_config cfg;
                    flame_config_init(&cfg);
                    cfg.preset = "candle";
                    require(flame_create(&cfg, &f[k]), nullptr, "flame_create");
                    require(flame_set_threads(f[k], k), f[k], "flame_set_threads");
                    for (int s = 0; s < 48; ++s) require(flame_step(f[k], dt), f[k], "fill");
                } else {
                    f[k] = full_flame(p.n, p.integrator, 0.0, k, p.jitter);
                }
                if (p.effects != 0xffffffffu) require(flame_set_effects(f[k], p.effects), f[k], "effects");
                if (p.spin >= 0.0) require(flame_set_thread_spin(f[k], p.spin), f[k], "flame_set_thread_spin");
            }
            flame_camera cam;
            require(flame_default_camera(f[1], 1.0f, &cam), f[1], "camera");
            const int reps = p.burst > 1 ? std::max(3, static_cast<int>(11 * quick))
                                         : std::max(5, static_cast<int>((p.n <= 10000 ? 61 : 31) * quick));
            time_paced(f, reps, [&](flame_t *g) {
                require(flame_step(g, dt), g, "step");
                if (p.render) require(flame_render_rgba(g, &cam, image.data(), 512, 512, 512 * 4), g, "render");
            }, ms, p.burst);
            flame_stats stats;
            stats.struct_size = sizeof stats;
            require(flame_get_stats(f[1], &stats), f[1], "stats");
            const uint64_t n = stats.particles;
            for (int k = 1; k <= 2; ++k) {
                require(flame_state_hash(f[k], &hash[k]), f[k], "hash");
                flame_destroy(f[k]);
            }
            std::printf("%-32s %8llu %12.4f %12.4f %8.2f %s\n", p.name, static_cast<unsigned long long>(n),
                        ms[1], ms[2], ms[1] / ms[2], hash[1] == hash[2] ? "equal" : "DIFFER");
            std::fflush(stdout);
            if (csv)
                for (int k = 1; k <= 2; ++k)
                    std::fprintf(csv, "paced_%u,%d,%llu,%.6f\n", static_cast<unsigned>(&p - paced), k,
                                 static_cast<unsigned long long>(p.n), ms[k]);
            if (hash[1] != hash[2]) return 1;
        }
    }
    if (csv) std::fclose(csv);
    return 0;
}
