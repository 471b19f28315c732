// The portable kernel (plain C++ the compiler vectorises: IEEE sqrt and
// division, so its vector and scalar code agree) and the run-time choice.
#include "interaction_kernel.hpp"

#include <algorithm>
#include <atomic>
#include <cfloat>
#include <cmath>

namespace flame3d {

FloatFrame FloatFrame::of_bounds(const double lo[3], const double hi[3], double eps) {
    FloatFrame f;
    double half = 0;
    // Halves first: bounds near +-DBL_MAX must not overflow.
    for (int a = 0; a < 3; ++a) {
        f.origin[a] = 0.5 * lo[a] + 0.5 * hi[a];
        half = std::max(half, 0.5 * hi[a] - 0.5 * lo[a]);
    }
    // The power of two at or above the half extent; a point cloud keeps 1.
    // An extent below 2^-900 is taken as 2^-900: the scale of a denormal
    // one (points born in a step of 1e-319 s) overflowed to infinity, and
    // 0 * inf made the positions NaN. Points that close lie within the frame's
    // resolution (2^-940) or eps of each other: coincident either way.
    int e = 0;
    if (half > 0 && std::isfinite(half)) std::frexp(std::max(half, 0x1p-900), &e);
    f.inv_scale = std::ldexp(1.0, -e);
    const double e2 = eps * f.inv_scale * eps * f.inv_scale;
    const double floor2 = resolution * resolution;
    f.eps2 = static_cast<float>(std::min(std::max(e2, floor2), double{FLT_MAX}));
    return f;
}

namespace {

constexpr uint32_t lanes = 16;

// Up to 16 targets, padded to 16: every target takes this one path.
void sum_chunk(const FloatPoints &t, uint32_t b, uint32_t nt, const FloatPoints &s, float eps2,
               double *ox, double *oy, double *oz) {
    float x[lanes] = {}, y[lanes] = {}, z[lanes] = {}, xl[lanes] = {}, yl[lanes] = {},
          zl[lanes] = {};
    std::copy_n(t.x + b, nt, x);
    std::copy_n(t.y + b, nt, y);
    std::copy_n(t.z + b, nt, z);
    // Sources without lo parts (distant ones): the targets' are left out too.
    if (s.xl) {
        std::copy_n(t.xl + b, nt, xl);
        std::copy_n(t.yl + b, nt, yl);
        std::copy_n(t.zl + b, nt, zl);
    }
    double sx[lanes] = {}, sy[lanes] = {}, sz[lanes] = {};
    for (uint32_t b0 = 0; b0 < s.n; b0 += source_block) {
        const uint32_t b1 = std::min(s.n, b0 + source_block);
        float ax[lanes] = {}, ay[lanes] = {}, az[lanes] = {};
        for (uint32_t m = b0; m < b1; ++m) {
            const float px = s.x[m], py = s.y[m], pz = s.z[m], w = s.w ? s.w[m] : 1.0f;
            const float pxl = s.xl ? s.xl[m] : 0.0f, pyl = s.xl ? s.yl[m] : 0.0f,
                        pzl = s.xl ? s.zl[m] : 0.0f;
            for (uint32_t l = 0; l < lanes; ++l) {
                const float dx = (px - x[l]) + (pxl - xl[l]);
                const float dy = (py - y[l]) + (pyl - yl[l]);
                const float dz = (pz - z[l]) + (pzl - zl[l]);
                const float d2 = dx * dx + dy * dy + dz * dz;
                // Itself and coincident pairs: w / inf = 0. Selecting d2
                // rather than the quotient leaves no division to make
                // conditional, which would stop the vectoriser.
                const float r = w / std::sqrt(d2 > eps2 ? d2 : INFINITY);
                ax[l] += dx * r;
                ay[l] += dy * r;
                az[l] += dz * r;
            }
        }
        for (uint32_t l = 0; l < lanes; ++l) {
            sx[l] += ax[l];
            sy[l] += ay[l];
            sz[l] += az[l];
        }
    }
    // The sums are of (s - t): the force is their negative.
    for (uint32_t l = 0; l < nt; ++l) {
        ox[l] -= sx[l];
        oy[l] -= sy[l];
        oz[l] -= sz[l];
    }
}

Kernel best_kernel() { return avx512_kernel_available() ? Kernel::avx512 : Kernel::portable; }

std::atomic<Kernel> &kernel_in_use() {
    static std::atomic<Kernel> k{best_kernel()};
    return k;
}

}  // namespace

void interaction_sum_portable(const FloatPoints &t, const FloatPoints &s, float eps2, double *ox,
                              double *oy, double *oz) {
    for (uint32_t b = 0; b < t.n; b += lanes) {
        const uint32_t n = std::min(lanes, t.n - b);
        sum_chunk(t, b, n, s, eps2, ox + b, oy + b, oz + b);
    }
}

void interaction_sum(const FloatPoints &t, const FloatPoints &s, float eps2, double *ox,
                     double *oy, double *oz) {
    if (kernel_in_use().load(std::memory_order_relaxed) == Kernel::avx512)
        interaction_sum_avx512(t, s, eps2, ox, oy, oz);
    else
        interaction_sum_portable(t, s, eps2, ox, oy, oz);
}

void set_interaction_kernel(Kernel k) {
    if (k == Kernel::automatic || (k == Kernel::avx512 && !avx512_kernel_available()))
        k = best_kernel();
    kernel_in_use().store(k, std::memory_order_relaxed);
}

Kernel interaction_kernel() { return kernel_in_use().load(std::memory_order_relaxed); }

const char *interaction_kernel_name() {
    return interaction_kernel() == Kernel::avx512 ? "avx512" : "portable";
}

}  // namespace flame3d
