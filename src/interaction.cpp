#include "interaction.hpp"

#include <cmath>

namespace flame3d {

void add_interaction_exact(const double *x, const double *y, const double *z, uint32_t n,
                           double k, double eps, double *vx, double *vy, double *vz) {
    const double eps2 = eps * eps;
    for (uint32_t i = 0; i < n; ++i) {
        double sx = 0, sy = 0, sz = 0;
        for (uint32_t m = 0; m < n; ++m) {
            const double dx = x[i] - x[m], dy = y[i] - y[m], dz = z[i] - z[m];
            const double d2 = dx * dx + dy * dy + dz * dz;
            // m == i has d2 == 0 and is skipped with the coincident pairs.
            if (d2 <= eps2) continue;
            const double inv = 1.0 / std::sqrt(d2);
            sx += dx * inv;
            sy += dy * inv;
            sz += dz * inv;
        }
        vx[i] += k * sx;
        vy[i] += k * sy;
        vz[i] += k * sz;
    }
}

}  // namespace flame3d
