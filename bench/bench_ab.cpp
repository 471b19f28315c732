// Two builds of the library side by side in one process: each loaded with
// dlopen(RTLD_LOCAL), so that both live at once with their own pools, and
// their steps interleaved (one and two threads of each, in turns), so that a
// change is timed in the same seconds as the code before it on this shared,
// noisy machine. The scenes are bench_scaling's light ones (the candle's
// emitter, N live, lifetimes jittered by half or not).
//
//   bench_ab A.so B.so [--integrator K] [--n N] [--jitter J] [--burst B] [--reps-scale S]
//
// A.so, B.so: two builds' libflame3d.so (for the code before a change, build
// it in a git worktree: git worktree add /tmp/old <commit>; cmake -S /tmp/old
// -B /tmp/old/build -DCMAKE_BUILD_TYPE=Release; cmake --build /tmp/old/build
// --target flame3d). --burst B: each flame steps B times in a row, the last
// B - B/2 timed (default 4: a loop of steps, the pool awake; 1: single steps
// in turns). Prints ms medians and ratios, and says where the four flames'
// states differ (as they must where B changes the results).
#include <dlfcn.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "flame3d.h"
#include "timing.hpp"

namespace {

struct Lib {
    void (*config_init)(flame_config *);
    flame_result (*create)(const flame_config *, flame_t **);
    flame_result (*set_threads)(flame_t *, uint32_t);
    flame_result (*set_effects)(flame_t *, uint32_t);
    flame_result (*step)(flame_t *, double);
    flame_result (*state_hash)(const flame_t *, uint64_t *);
    const char *(*last_error)(const flame_t *);
    void (*destroy)(flame_t *);
};

template <class T>
void symbol(void *h, const char *path, const char *name, T &f) {
    f = reinterpret_cast<T>(dlsym(h, name));
    if (!f) {
        std::fprintf(stderr, "bench_ab: %s has no %s\n", path, name);
        std::exit(2);
    }
}

Lib load(const char *path) {
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        std::fprintf(stderr, "bench_ab: %s\n", dlerror());
        std::exit(2);
    }
    Lib l;
    symbol(h, path, "flame_config_init", l.config_init);
    symbol(h, path, "flame_create", l.create);
    symbol(h, path, "flame_set_threads", l.set_threads);
    symbol(h, path, "flame_set_effects", l.set_effects);
    symbol(h, path, "flame_step", l.step);
    symbol(h, path, "flame_state_hash", l.state_hash);
    symbol(h, path, "flame_last_error", l.last_error);
    symbol(h, path, "flame_destroy", l.destroy);
    return l;
}

using bench::median;
using bench::now_ms;

constexpr double lifetime = 10.0 / 24.0, dt = 1.0 / 24.0;

void require(const Lib &l, flame_result r, const flame_t *f, const char *what) {
    if (r == FLAME_OK) return;
    std::fprintf(stderr, "bench_ab: %s: %s\n", what, l.last_error(f));
    std::exit(1);
}

// bench_scaling's light scene: filled with the buoyancy on, as it does.
flame_t *make(const Lib &l, uint64_t n, int integrator, double jitter, uint32_t threads, uint32_t effects) {
    char text[1024];
    std::snprintf(text, sizeof text,
                  "base = \"candle\"\n[params]\nemit.rate = %.17g\nemit.grid = 200\nemit.size = 0.6\n"
                  "particle.lifetime_jitter = %.17g\nsim.integrator = %d\ninteraction.theta = 0\n"
                  "interaction.k = %.17g\n",
                  static_cast<double>(n) / lifetime, jitter, integrator, 1.5e-3 * 80.0 / static_cast<double>(n));
    flame_config cfg;
    l.config_init(&cfg);
    cfg.scene_text = text;
    cfg.max_particles = static_cast<uint32_t>(n + n / 8 + 64);
    flame_t *f = nullptr;
    require(l, l.create(&cfg, &f), nullptr, "flame_create");
    require(l, l.set_threads(f, threads), f, "flame_set_threads");
    require(l, l.set_effects(f, FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_TEMPERATURE_FADE), f, "effects");
    for (double t = 0; t < 2 * lifetime * (1.05 + jitter / 2); t += dt) require(l, l.step(f, dt), f, "fill");
    require(l, l.set_effects(f, effects), f, "effects");
    return f;
}

}  // namespace

int main(int argc, char **argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: bench_ab A.so B.so [--integrator K] [--n N] [--jitter J] [--burst B] "
                             "[--reps-scale S]\n");
        return 2;
    }
    const Lib lib[2] = {load(argv[1]), load(argv[2])};
    int integrator = 0, burst = 4;
    uint64_t only_n = 0;
    double only_jitter = -1.0, scale = 1.0;
    for (int i = 3; i + 1 < argc; i += 2) {
        if (!std::strcmp(argv[i], "--integrator")) integrator = std::atoi(argv[i + 1]);
        else if (!std::strcmp(argv[i], "--n")) only_n = std::strtoull(argv[i + 1], nullptr, 10);
        else if (!std::strcmp(argv[i], "--jitter")) only_jitter = std::atof(argv[i + 1]);
        else if (!std::strcmp(argv[i], "--burst")) burst = std::max(1, std::atoi(argv[i + 1]));
        else if (!std::strcmp(argv[i], "--reps-scale")) scale = std::atof(argv[i + 1]);
        else {
            std::fprintf(stderr, "bench_ab: unknown option %s\n", argv[i]);
            return 2;
        }
    }
    struct Scene {
        const char *name;
        uint32_t effects;
    };
    const Scene scenes[] = {
        {"births, update, deaths", 0},
        {"+ buoyancy", FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_TEMPERATURE_FADE},
        {"+ buoyancy + wind", FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_TEMPERATURE_FADE | FLAME_EFFECT_WIND},
        {"+ vortices", FLAME_EFFECT_RANDOM_VORTICES | FLAME_EFFECT_FIXED_VORTICES},
    };
    std::printf("integrator %d, %d steps in a row (the last %d timed); ms a step\n", integrator, burst,
                burst - burst / 2);
    std::printf("%-22s %6s %8s %10s %10s %10s %10s  %7s %7s %7s %7s\n", "effects", "jitter", "N", "A 1t", "A 2t",
                "B 1t", "B 2t", "A 1/2", "B 1/2", "B/A 1t", "B/A 2t");
    for (const Scene &sc : scenes)
        for (double jitter : {0.5, 0.0})
            for (uint64_t n : {uint64_t{10000}, uint64_t{100000}, uint64_t{1000000}}) {
                if ((only_n && n != only_n) || (only_jitter >= 0 && jitter != only_jitter)) continue;
                flame_t *f[2][2];
                for (int l = 0; l < 2; ++l)
                    for (int t = 0; t < 2; ++t) f[l][t] = make(lib[l], n, integrator, jitter, t + 1, sc.effects);
                const int reps = std::max(
                    3, static_cast<int>((n <= 10000 ? 151 : n <= 100000 ? 51 : 9) * scale));
                std::vector<double> ms[2][2];
                for (int r = 0; r < reps; ++r)
                    for (int k = 0; k < 4; ++k) {
                        const int which = (k + r) % 4, l = which / 2, t = which % 2;
                        for (int b = 0; b < burst; ++b) {
                            const double t0 = now_ms();
                            require(lib[l], lib[l].step(f[l][t], dt), f[l][t], "step");
                            if (b >= burst / 2) ms[l][t].push_back(now_ms() - t0);
                        }
                    }
                uint64_t h[2][2];
                for (int l = 0; l < 2; ++l)
                    for (int t = 0; t < 2; ++t) {
                        require(lib[l], lib[l].state_hash(f[l][t], &h[l][t]), f[l][t], "hash");
                        lib[l].destroy(f[l][t]);
                    }
                double m[2][2];
                for (int l = 0; l < 2; ++l)
                    for (int t = 0; t < 2; ++t) m[l][t] = median(ms[l][t]);
                const bool same = h[0][0] == h[0][1] && h[1][0] == h[1][1] && h[0][0] == h[1][0];
                std::printf("%-22s %6.1f %8llu %10.4f %10.4f %10.4f %10.4f  %7.2f %7.2f %7.2f %7.2f%s\n", sc.name,
                            jitter, static_cast<unsigned long long>(n), m[0][0], m[0][1], m[1][0], m[1][1],
                            m[0][0] / m[0][1], m[1][0] / m[1][1], m[1][0] / m[0][0], m[1][1] / m[0][1],
                            same ? "" : "  states differ");
                std::fflush(stdout);
            }
    return 0;
}
