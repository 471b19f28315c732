#include "params.hpp"

#include <cmath>
#include <cstring>

#include "message.hpp"

namespace flame3d {
namespace {

// Indexed by flame_param; the order is the enum's. Defaults are the candle's.
const ParamInfo table[param_count] = {
    {"sim.max_substep", 1e-6, 1.0, 1.0 / 24.0, false},
    {"particle.lifetime", 1e-3, 3600.0, 10.0 / 24.0, false},
    {"emit.rate", 0.0, 1e7, 192.0, false},
    {"emit.grid", 1.0, 1024.0, 3.0, true},
    {"emit.size", 0.0, 1e4, 0.05, false},
    {"emit.jitter", 0.0, 1.0, 1.0, false},
    {"buoyancy.k", -1e4, 1e4, 1.4, false},
    {"temperature.max", 0.0, 1e6, 1.0, false},
    {"temperature.curve", 0.0, 1.0, 1.0, true},
    {"interaction.k", -1e3, 1e3, 0.0015, false},
    {"vortex.count", 0.0, 4096.0, 6.0, true},
    {"vortex.radius_min", 1e-4, 1e4, 0.15, false},
    {"vortex.radius_max", 1e-4, 1e4, 0.3, false},
    {"vortex.core_ratio", 0.01, 0.99, 0.3, false},
    {"vortex.speed_min", 0.0, 1e4, 0.2, false},
    {"vortex.speed_max", 0.0, 1e4, 0.5, false},
    {"vortex.lifetime_min", 1e-3, 1e6, 0.4, false},
    {"vortex.lifetime_max", 1e-3, 1e6, 1.2, false},
    {"color.r", 0.0, 1e3, 0.6, false},
    {"color.g", 0.0, 1e3, 0.26, false},
    {"color.b", 0.0, 1e3, 0.08, false},
    {"color.threshold", 1e-9, 1e6, 1.0, false},
    {"render.radius", 1e-6, 1e4, 0.1, false},
    {"render.triangles", 3.0, 64.0, 10.0, true},
    {"particle.lifetime_jitter", 0.0, 1.0, 0.5, false},
    {"wind.x", -1e4, 1e4, 0.0, false},
    {"wind.y", -1e4, 1e4, 0.0, false},
    {"wind.z", -1e4, 1e4, 0.0, false},
    {"vortex.drift", -1e4, 1e4, 0.0, false},
    {"fixed.speed_scale", 0.0, 1e3, 1.0, false},
    {"render.accumulate", 0.0, 1.0, 1.0, true},
    {"sim.integrator", 0.0, 2.0, 1.0, true},
    {"interaction.theta", 0.0, 2.0, 0.0, false},
    {"render.samples", 1.0, 16.0, 1.0, true},
};

// Pairs (lower, upper) that must satisfy lower <= upper.
const int ordered_pairs[][2] = {
    {FLAME_PARAM_VORTEX_RADIUS_MIN, FLAME_PARAM_VORTEX_RADIUS_MAX},
    {FLAME_PARAM_VORTEX_SPEED_MIN, FLAME_PARAM_VORTEX_SPEED_MAX},
    {FLAME_PARAM_VORTEX_LIFETIME_MIN, FLAME_PARAM_VORTEX_LIFETIME_MAX},
};

}  // namespace

const ParamInfo &param_info(int id) { return table[id]; }

int param_find(const char *name) {
    for (int i = 0; i < param_count; ++i)
        if (std::strcmp(table[i].name, name) == 0) return i;
    return -1;
}

Params::Params() {
    for (int i = 0; i < param_count; ++i) v[i] = table[i].default_value;
}

std::string param_check_value(int id, double value) {
    const ParamInfo &info = table[id];
    if (!std::isfinite(value))
        return strf("%s must be finite, got %g; allowed range [%g, %g]", info.name, value,
                    info.min_value, info.max_value);
    if (value < info.min_value || value > info.max_value)
        return strf("%s = %.17g is out of range; allowed range [%g, %g]", info.name, value,
                    info.min_value, info.max_value);
    if (info.integer && value != std::floor(value))
        return strf("%s must be an integer, got %.17g; allowed range [%g, %g]", info.name, value,
                    info.min_value, info.max_value);
    return "";
}

std::string param_check(const Params &p, int id, double value) {
    std::string bad = param_check_value(id, value);
    if (!bad.empty()) return bad;
    for (const auto &pair : ordered_pairs) {
        const char *lo = table[pair[0]].name, *hi = table[pair[1]].name;
        if (id == pair[0] && value > p.v[pair[1]])
            return strf("%s = %.17g exceeds %s = %.17g; raise %s first", lo, value, hi,
                        p.v[pair[1]], hi);
        if (id == pair[1] && value < p.v[pair[0]])
            return strf("%s = %.17g is below %s = %.17g; lower %s first", hi, value, lo,
                        p.v[pair[0]], lo);
    }
    return "";
}

std::string param_check_order(const Params &p) {
    for (const auto &pair : ordered_pairs)
        if (p.v[pair[0]] > p.v[pair[1]])
            return strf("%s = %.17g exceeds %s = %.17g", table[pair[0]].name, p.v[pair[0]],
                        table[pair[1]].name, p.v[pair[1]]);
    return "";
}

}  // namespace flame3d
