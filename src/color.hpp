// The colour of a particle (paper 3 (1), Fig. 10): C_n = C_max min(e / e_s, 1).
// A scene may shape it with a colour ramp (the paper's future work: colour
// that changes with combustion, a gas burner's blue): C_n = C_max * ramp(x)
// channel by channel, x = min(e / e_s, 1). The default ramp is the identity,
// black at 0 to white at 1, which is the paper's rule exactly.
#pragma once
#include <algorithm>

namespace flame3d {

struct ColorRamp {
    static constexpr int max_stops = 16;
    struct Stop {
        double t;       // in [0, 1], ascending
        double rgb[3];  // multipliers of C_max
    };
    Stop stops[max_stops] = {{0.0, {0.0, 0.0, 0.0}}, {1.0, {1.0, 1.0, 1.0}}};
    int count = 2;

    // ramp(x) for channel c; flat beyond the first and last stops.
    double at(double x, int c) const {
        if (x <= stops[0].t) return stops[0].rgb[c];
        for (int i = 1; i < count; ++i)
            if (x <= stops[i].t) {
                const Stop &a = stops[i - 1], &b = stops[i];
                const double f = b.t > a.t ? (x - a.t) / (b.t - a.t) : 1.0;
                return a.rgb[c] + (b.rgb[c] - a.rgb[c]) * f;
            }
        return stops[count - 1].rgb[c];
    }
};

// C_n, channel c, for C_max channel c_max.
inline double particle_color(const ColorRamp &ramp, int c, double c_max, double e, double e_s) {
    return c_max * ramp.at(std::min(e / e_s, 1.0), c);
}

}  // namespace flame3d
