// make bench: what each effect costs, side by side in one run (issue 5).
//
// A 10,000-particle flame is stepped with each effect alone and with all of
// them; then 1,000 random vortices with and without the spatial selection of
// the vortex grid. Every figure is the median of several repetitions of the
// wall time of one step of 1/24 s, on one thread, on this machine.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "presets.hpp"
#include "simulation.hpp"

using namespace flame3d;

namespace {

// 10,000 live particles: the candle's emission scaled up on a wider grid.
Scene big_scene() {
    Scene s = *preset_find("candle");
    Params &p = s.params;
    p[FLAME_PARAM_EMIT_RATE] = 10000.0 / p[FLAME_PARAM_PARTICLE_LIFETIME];
    p[FLAME_PARAM_EMIT_GRID] = 100;
    p[FLAME_PARAM_EMIT_SIZE] = 0.6;
    p[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] = 0;
    // One force evaluation a substep (Euler) and the exact interaction: the
    // cost of each effect itself, whatever the preset's accuracy settings.
    p[FLAME_PARAM_SIM_INTEGRATOR] = 0;
    p[FLAME_PARAM_INTERACTION_THETA] = 0;
    p[FLAME_PARAM_INTERACTION_K] = 1e-5;
    p[FLAME_PARAM_WIND_X] = 0.2;
    p[FLAME_PARAM_VORTEX_DRIFT] = 0.3;
    s.vortex_region = {{-0.5, 0.0, -0.5}, {0.5, 1.5, 0.5}};
    return s;
}

double now_ms() {
    using namespace std::chrono;
    return duration<double, std::milli>(steady_clock::now().time_since_epoch()).count();
}

struct Timing {
    double median_ms;
    uint32_t particles;
    Counters counters;
};

// Median over reps of one step's time, after filling the flame.
Timing time_steps(const Scene &s, int grid_mode, int reps) {
    Simulation sim(s, 1, 16384);
    sim.force_vortex_grid(grid_mode);
    sim.step(s.params[FLAME_PARAM_PARTICLE_LIFETIME] * 1.05);  // full: steady state
    std::vector<double> t;
    for (int r = 0; r < reps; ++r) {
        const double t0 = now_ms();
        sim.step(1.0 / 24);
        t.push_back(now_ms() - t0);
    }
    std::sort(t.begin(), t.end());
    return {t[t.size() / 2], sim.particles().count, sim.counters()};
}

}  // namespace

int main(int argc, char **argv) {
    const int reps = argc > 1 ? std::max(3, std::atoi(argv[1])) : 7;
    std::printf("flame3d bench_effects: median of %d steps of 1/24 s, one thread\n\n", reps);

    struct Case {
        const char *name;
        uint32_t effects;
    };
    const Case cases[] = {
        {"nothing (emission and motion only)", 0},
        {"buoyancy", FLAME_EFFECT_BUOYANCY},
        {"wind", FLAME_EFFECT_WIND},
        {"temperature_fade (with buoyancy)", FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_TEMPERATURE_FADE},
        {"fixed_vortices (8)", FLAME_EFFECT_FIXED_VORTICES},
        {"random_vortices (6)", FLAME_EFFECT_RANDOM_VORTICES},
        {"vortex_drift (with random_vortices)", FLAME_EFFECT_RANDOM_VORTICES | FLAME_EFFECT_VORTEX_DRIFT},
        {"interaction (exact, all pairs)", FLAME_EFFECT_INTERACTION},
        {"all", FLAME_EFFECT_ALL},
    };
    const Scene base = big_scene();
    double all_ms = 0, buoy_ms = 0, inter_ms = 0;
    std::printf("| effects enabled | particles | ms per step | vs all |\n|---|---|---|---|\n");
    std::vector<Timing> results;
    for (const Case &c : cases) {
        Scene s = base;
        s.effects = c.effects;
        s.params[FLAME_PARAM_TEMPERATURE_CURVE] = (c.effects & FLAME_EFFECT_TEMPERATURE_FADE) ? 1 : 0;
        results.push_back(time_steps(s, -1, reps));
    }
    all_ms = results.back().median_ms;
    for (size_t i = 0; i < results.size(); ++i) {
        std::printf("| %s | %u | %.3f | %.4f |\n", cases[i].name, results[i].particles,
                    results[i].median_ms, results[i].median_ms / all_ms);
        if (cases[i].effects == FLAME_EFFECT_BUOYANCY) buoy_ms = results[i].median_ms;
        if (cases[i].effects == FLAME_EFFECT_INTERACTION) inter_ms = results[i].median_ms;
    }
    std::printf("\nbuoyancy alone / interaction alone: %.5f (1 : %.0f)\n", buoy_ms / inter_ms,
                inter_ms / buoy_ms);

    // 1,000 random vortices: the grid against visiting every vortex.
    Scene v = base;
    v.effects = FLAME_EFFECT_RANDOM_VORTICES | FLAME_EFFECT_BUOYANCY;
    v.params[FLAME_PARAM_VORTEX_COUNT] = 1000;
    v.params[FLAME_PARAM_VORTEX_RADIUS_MIN] = 0.03;
    v.params[FLAME_PARAM_VORTEX_RADIUS_MAX] = 0.06;
    const Timing brute = time_steps(v, 0, reps), grid = time_steps(v, 1, reps);
    // The ideal: the vortices whose sphere holds a point, on average, is their
    // number times the mean sphere's volume over the region's (R grows from
    // R(0) to 2 R(0) over a life: the mean of (1 + u)^3 is 3.75).
    const Box &b = v.vortex_region;
    const double region = (b.hi.x - b.lo.x) * (b.hi.y - b.lo.y) * (b.hi.z - b.lo.z);
    double sphere = 0;
    for (int i = 0; i <= 100; ++i) {
        const double r0 = 0.03 + 0.03 * i / 100.0;
        sphere += 4.0 / 3.0 * 3.14159265358979 * r0 * r0 * r0 * 3.75 / 101.0;
    }
    auto visits = [](const Timing &t) {
        return static_cast<double>(t.counters.vortex) / static_cast<double>(t.counters.force);
    };
    std::printf("\n| 1,000 random vortices, %u particles | ms per step | vortex visits per particle |\n"
                "|---|---|---|\n", brute.particles);
    std::printf("| every vortex | %.3f | %.1f |\n", brute.median_ms, visits(brute));
    std::printf("| grid selection | %.3f | %.1f |\n", grid.median_ms, visits(grid));
    std::printf("\ngrid: %.1fx faster, %.0fx fewer visits; spheres holding a point, on average: %.2f "
                "(region / mean sphere volume: %.0f)\n",
                brute.median_ms / grid.median_ms, visits(brute) / visits(grid),
                1000 * sphere / region, region / sphere);
    return 0;
}
