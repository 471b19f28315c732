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

// u's components (xxxx .. zzzz) as products of two of b's (xx xy xz yy yz
// zz), and the component for axis a times t's (xxx .. zzz).
constexpr int quartic_pairs[15][2] = {{0, 0}, {0, 1}, {0, 2}, {0, 3}, {0, 4}, {0, 5}, {1, 3}, {1, 4},
                                      {1, 5}, {2, 5}, {3, 3}, {3, 4}, {3, 5}, {4, 5}, {5, 5}};
constexpr int quartic_of[3][10] = {{0, 1, 2, 3, 4, 5, 6, 7, 8, 9},
                                   {1, 3, 4, 6, 7, 8, 10, 11, 12, 13},
                                   {2, 4, 5, 7, 8, 9, 11, 12, 13, 14}};

// The expansion's sources, 16 a lane each: r0 = c - s, and the weight; lanes
// past the list have r0 = 0 and w = 0, so they are skipped.
void expansion_lanes(const FloatPoints &s, const float c[3], uint32_t b, uint32_t n, float *rx,
                     float *ry, float *rz, float *w) {
    for (uint32_t l = 0; l < lanes; ++l) {
        const uint32_t m = b + l;
        const bool in = l < n;
        rx[l] = in ? (c[0] - s.x[m]) - (s.xl ? s.xl[m] : 0.0f) : 0.0f;
        ry[l] = in ? (c[1] - s.y[m]) - (s.xl ? s.yl[m] : 0.0f) : 0.0f;
        rz[l] = in ? (c[2] - s.z[m]) - (s.xl ? s.zl[m] : 0.0f) : 0.0f;
        w[l] = in ? (s.w ? s.w[m] : 1.0f) : 0.0f;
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

void expansion_add_portable(const FloatPoints &s, const float c[3], float eps2,
                            LocalExpansion &e) {
    const float e2 = std::max(eps2, expansion_eps2_floor);
    const bool third = e.h > 0;
    const auto h = static_cast<float>(e.h);
    for (uint32_t b0 = 0; b0 < s.n; b0 += source_block) {
        const uint32_t b1 = std::min(s.n, b0 + source_block);
        // The 23 sums in LocalExpansion's order, a lane each, and the third
        // order's 22.
        float f[3][lanes] = {}, a[lanes] = {}, bb[6][lanes] = {}, v[3][lanes] = {},
              t[10][lanes] = {}, p[lanes] = {}, ss[6][lanes] = {}, uu[15][lanes] = {};
        for (uint32_t m = b0; m < b1; m += lanes) {
            float rx[lanes], ry[lanes], rz[lanes], w[lanes];
            expansion_lanes(s, c, m, std::min(lanes, b1 - m), rx, ry, rz, w);
            for (uint32_t l = 0; l < lanes; ++l) {
                const float r2 = rx[l] * rx[l] + ry[l] * ry[l] + rz[l] * rz[l];
                // 1 / R, or 0: the skipped sources then add exact zeros.
                const float u = 1.0f / std::sqrt(r2 > e2 ? r2 : INFINITY);
                const float nx = rx[l] * u, ny = ry[l] * u, nz = rz[l] * u;
                const float wr = w[l] * u, wr2 = wr * u;  // w / R, w / R^2
                const float xx = nx * nx, xy = nx * ny, xz = nx * nz, yy = ny * ny,
                            yz = ny * nz, zz = nz * nz;
                const float vx = wr2 * nx, vy = wr2 * ny, vz = wr2 * nz;
                f[0][l] += wr * rx[l];
                f[1][l] += wr * ry[l];
                f[2][l] += wr * rz[l];
                a[l] += wr;
                // n n in b's order; t = v n n: x times all six, y times the
                // last three (yy yz zz), z times zz.
                const float nn[6] = {xx, xy, xz, yy, yz, zz};
                for (int k = 0; k < 6; ++k) {
                    bb[k][l] += wr * nn[k];
                    t[k][l] += vx * nn[k];
                }
                for (int k = 3; k < 6; ++k) t[3 + k][l] += vy * nn[k];
                t[9][l] += vz * zz;
                v[0][l] += vx;
                v[1][l] += vy;
                v[2][l] += vz;
                if (third) {
                    // w h / R^3 as (w / R^2) (h / R): h / R <= 1 keeps it in range.
                    const float pl = wr2 * (h * u);
                    p[l] += pl;
                    for (int k = 0; k < 6; ++k) ss[k][l] += pl * nn[k];
                    for (int k = 0; k < 15; ++k)
                        uu[k][l] += pl * nn[quartic_pairs[k][0]] * nn[quartic_pairs[k][1]];
                }
            }
        }
        // Each lane into double, in lane order.
        for (uint32_t l = 0; l < lanes; ++l) {
            for (int i = 0; i < 3; ++i) e.f[i] += f[i][l];
            e.a += a[l];
            for (int i = 0; i < 6; ++i) e.b[i] += bb[i][l];
            for (int i = 0; i < 3; ++i) e.v[i] += v[i][l];
            for (int i = 0; i < 10; ++i) e.t[i] += t[i][l];
            if (third) {
                e.p += p[l];
                for (int i = 0; i < 6; ++i) e.s[i] += ss[i][l];
                for (int i = 0; i < 15; ++i) e.u[i] += uu[i][l];
            }
        }
    }
}

void expansion_add(const FloatPoints &s, const float c[3], float eps2, LocalExpansion &e) {
    if (kernel_in_use().load(std::memory_order_relaxed) == Kernel::avx512)
        expansion_add_avx512(s, c, eps2, e);
    else
        expansion_add_portable(s, c, eps2, e);
}

void expansion_apply(const LocalExpansion &e, const float c[3], const FloatPoints &t, double *ox,
                     double *oy, double *oz) {
    for (uint32_t i = 0; i < t.n; ++i) {
        const double dx = (double{t.x[i]} - c[0]) + (t.xl ? t.xl[i] : 0.0);
        const double dy = (double{t.y[i]} - c[1]) + (t.xl ? t.yl[i] : 0.0);
        const double dz = (double{t.z[i]} - c[2]) + (t.xl ? t.zl[i] : 0.0);
        // d d in b's order, the off-diagonal ones twice (they are in t twice).
        const double xx = dx * dx, xy = 2 * dx * dy, xz = 2 * dx * dz, yy = dy * dy,
                     yz = 2 * dy * dz, zz = dz * dz;
        const double vd = e.v[0] * dx + e.v[1] * dy + e.v[2] * dz, d2 = xx + yy + zz;
        const double *b = e.b, *q = e.t;
        ox[i] += e.f[0] + e.a * dx - (b[0] * dx + b[1] * dy + b[2] * dz) +
                 1.5 * (q[0] * xx + q[1] * xy + q[2] * xz + q[3] * yy + q[4] * yz + q[5] * zz) -
                 dx * vd - 0.5 * e.v[0] * d2;
        oy[i] += e.f[1] + e.a * dy - (b[1] * dx + b[3] * dy + b[4] * dz) +
                 1.5 * (q[1] * xx + q[3] * xy + q[4] * xz + q[6] * yy + q[7] * yz + q[8] * zz) -
                 dy * vd - 0.5 * e.v[1] * d2;
        oz[i] += e.f[2] + e.a * dz - (b[2] * dx + b[4] * dy + b[5] * dz) +
                 1.5 * (q[2] * xx + q[4] * xy + q[5] * xz + q[7] * yy + q[8] * yz + q[9] * zz) -
                 dz * vd - 0.5 * e.v[2] * d2;
        if (e.h > 0) {
            // (1.5 d (s:dd) - 0.5 d |d|^2 p + 1.5 |d|^2 (s d) - 2.5 (u ddd)) / h.
            const double *m = e.s, *u = e.u;
            const double sdd = m[0] * xx + m[1] * xy + m[2] * xz + m[3] * yy + m[4] * yz + m[5] * zz;
            const double sd[3] = {m[0] * dx + m[1] * dy + m[2] * dz, m[1] * dx + m[3] * dy + m[4] * dz,
                                  m[2] * dx + m[4] * dy + m[5] * dz};
            // d d d in t's order, each with its count of orderings.
            const double c3[10] = {dx * dx * dx,     3 * dx * dx * dy, 3 * dx * dx * dz,
                                   3 * dx * dy * dy, 6 * dx * dy * dz, 3 * dx * dz * dz,
                                   dy * dy * dy,     3 * dy * dy * dz, 3 * dy * dz * dz,
                                   dz * dz * dz};
            double uddd[3] = {0, 0, 0};
            for (int a = 0; a < 3; ++a)
                for (int k = 0; k < 10; ++k) uddd[a] += u[quartic_of[a][k]] * c3[k];
            const double common = 1.5 * sdd - 0.5 * d2 * e.p, inv = 1.0 / e.h;
            const double d[3] = {dx, dy, dz};
            double *out[3] = {ox + i, oy + i, oz + i};
            for (int a = 0; a < 3; ++a)
                *out[a] += (d[a] * common + 1.5 * d2 * sd[a] - 2.5 * uddd[a]) * inv;
        }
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
