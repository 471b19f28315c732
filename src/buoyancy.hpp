// The virtual temperature and the buoyancy it drives (paper 2.2 (2), Fig. 6).
#pragma once
#include <algorithm>
#include <cmath>

namespace flame3d {

enum TemperatureCurve { temperature_paper = 0, temperature_fade = 1 };

// e(t) for a particle of age t and lifetime T.
//   paper: e_max exp(t/T - 1): from e_max/e at birth to e_max at death. The
//          paper notes (4.1) that particles vanishing this hot look unnatural.
//   fade:  the paper's curve times (1 - (t/T)^4): the same rise through most
//          of the life, then continuously down to 0 at death.
// The temperature is defined over the life only: an RK stage past a death
// inside the substep sees the temperature at death.
inline double temperature(int curve, double e_max, double age, double T) {
    const double u = std::min(age / T, 1.0);
    const double e = e_max * std::exp(u - 1.0);
    if (curve == temperature_fade) {
        const double u2 = u * u;
        return e * (1.0 - u2 * u2);
    }
    return e;
}

// F_a = k_a e(t) U: the vertical velocity buoyancy gives (U = +y).
inline double buoyancy_velocity(double k_a, double e) { return k_a * e; }

}  // namespace flame3d
