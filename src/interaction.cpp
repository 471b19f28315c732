#include "interaction.hpp"

#include <algorithm>
#include <cmath>

#include "interaction_kernel.hpp"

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

void ExactInteraction::reserve(uint32_t n) {
    f_.resize(n);
}

void ExactInteraction::add(const double *x, const double *y, const double *z, uint32_t n,
                           double k, double eps, double *vx, double *vy, double *vz,
                           const TaskSystem &tasks) {
    if (n == 0) return;
    double lo[3] = {x[0], y[0], z[0]}, hi[3] = {x[0], y[0], z[0]};
    for (uint32_t i = 1; i < n; ++i) {
        const double p[3] = {x[i], y[i], z[i]};
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], p[a]);
            hi[a] = std::max(hi[a], p[a]);
        }
    }
    const FloatFrame f = FloatFrame::of_bounds(lo, hi, eps);
    for (uint32_t i = 0; i < n; ++i) f_.set(i, f, x[i], y[i], z[i]);
    const FloatPoints all = f_.points(0, n);
    // A range of targets is a million pairs at least (0.1 ms): worth waking a
    // worker for. At 1,000 particles two threads were slower than one.
    const uint32_t min_range = std::max<uint32_t>(64, (1u << 20) / n);
    tasks.parallel_for(n, min_range, [&](uint32_t b, uint32_t e, uint32_t) {
        constexpr uint32_t chunk = 64;
        for (uint32_t c = b; c < e; c += chunk) {
            const uint32_t m = std::min(chunk, e - c);
            double fx[chunk] = {}, fy[chunk] = {}, fz[chunk] = {};
            interaction_sum(f_.points(c, m), all, f.eps2, fx, fy, fz);
            for (uint32_t j = 0; j < m; ++j) {
                vx[c + j] += k * fx[j];
                vy[c + j] += k * fy[j];
                vz[c + j] += k * fz[j];
            }
        }
    });
}

}  // namespace flame3d
