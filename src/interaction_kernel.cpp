// The portable kernel (plain C++ the compiler vectorises: IEEE sqrt and
// division, so its vector and scalar code agree) and the run-time choice.
#include "interaction_kernel.hpp"

#include <algorithm>
#include <atomic>
#include <cfloat>
#include <cmath>
#include <utility>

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
// zz).
constexpr int quartic_pairs[15][2] = {{0, 0}, {0, 1}, {0, 2}, {0, 3}, {0, 4}, {0, 5}, {1, 3}, {1, 4},
                                      {1, 5}, {2, 5}, {3, 3}, {3, 4}, {3, 5}, {4, 5}, {5, 5}};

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

namespace {
// Where a symmetric tensor's component with indices (i, j, ..) sits in
// LocalExpansion's order for its rank (the sorted tuples in lexicographic
// order: xx xy xz yy yz zz; xxx xxy .. zzz; xxxx .. zzzz), and its count of
// orderings (of the sorted tuple).
struct SymTables {
    int s2[3][3], s3[3][3][3], s4[3][3][3][3];
    int n2[3][3], n3[3][3][3];
    SymTables() {
        int at = 0;
        for (int i = 0; i < 3; ++i)
            for (int j = i; j < 3; ++j) {
                for (const auto &p : {std::pair{i, j}, {j, i}}) s2[p.first][p.second] = at;
                n2[i][j] = n2[j][i] = i == j ? 1 : 2;
                ++at;
            }
        at = 0;
        for (int i = 0; i < 3; ++i)
            for (int j = i; j < 3; ++j)
                for (int k = j; k < 3; ++k) {
                    const int t[3] = {i, j, k};
                    const int n = i == k ? 1 : (i == j || j == k) ? 3 : 6;
                    int p[3] = {0, 1, 2};
                    do {
                        s3[t[p[0]]][t[p[1]]][t[p[2]]] = at;
                        n3[t[p[0]]][t[p[1]]][t[p[2]]] = n;
                    } while (std::next_permutation(p, p + 3));
                    ++at;
                }
        at = 0;
        for (int i = 0; i < 3; ++i)
            for (int j = i; j < 3; ++j)
                for (int k = j; k < 3; ++k)
                    for (int l = k; l < 3; ++l) {
                        const int t[4] = {i, j, k, l};
                        int p[4] = {0, 1, 2, 3};
                        do {
                            s4[t[p[0]]][t[p[1]]][t[p[2]]][t[p[3]]] = at;
                        } while (std::next_permutation(p, p + 4));
                        ++at;
                    }
    }
};
const SymTables &sym() {
    static const SymTables t;
    return t;
}
}  // namespace

// The expansion as a cubic polynomial in d for each axis (coefficients of
// 1, d_j, the 6 products d_j d_k and the 10 d_i d_j d_k, in b's and t's
// orders), made once, then evaluated at each target.
void expansion_apply(const LocalExpansion &e, const float c[3], const FloatPoints &t, double *ox,
                     double *oy, double *oz) {
    const SymTables &y = sym();
    double c1[3][3] = {}, c2[3][6] = {}, c3[3][10] = {};
    const double inv = e.h > 0 ? 1.0 / e.h : 0.0;
    for (int a = 0; a < 3; ++a) {
        // d - n (n.d) over R, summed: a d - b d.
        c1[a][a] += e.a;
        for (int j = 0; j < 3; ++j) c1[a][j] -= e.b[y.s2[a][j]];
        // 1.5 t:dd - d (v.d) - 0.5 v |d|^2.
        for (int j = 0; j < 3; ++j)
            for (int k = j; k < 3; ++k) c2[a][y.s2[j][k]] += 1.5 * e.t[y.s3[a][j][k]] * y.n2[j][k];
        for (int j = 0; j < 3; ++j) {
            c2[a][y.s2[a][j]] -= e.v[j];
            c2[a][y.s2[j][j]] -= 0.5 * e.v[a];
        }
        if (e.h > 0) {
            // (1.5 d (s:dd) - 0.5 d |d|^2 p + 1.5 |d|^2 (s d) - 2.5 u ddd) / h.
            for (int j = 0; j < 3; ++j)
                for (int k = j; k < 3; ++k) c3[a][y.s3[a][j][k]] += 1.5 * inv * e.s[y.s2[j][k]] * y.n2[j][k];
            for (int j = 0; j < 3; ++j) {
                c3[a][y.s3[a][j][j]] -= 0.5 * inv * e.p;
                for (int k = 0; k < 3; ++k) c3[a][y.s3[j][j][k]] += 1.5 * inv * e.s[y.s2[a][k]];
            }
            for (int i = 0; i < 3; ++i)
                for (int j = i; j < 3; ++j)
                    for (int k = j; k < 3; ++k)
                        c3[a][y.s3[i][j][k]] -= 2.5 * inv * e.u[y.s4[a][i][j][k]] * y.n3[i][j][k];
        }
    }
    double *const out[3] = {ox, oy, oz};
    for (uint32_t i = 0; i < t.n; ++i) {
        const double dx = (double{t.x[i]} - c[0]) + (t.xl ? t.xl[i] : 0.0);
        const double dy = (double{t.y[i]} - c[1]) + (t.xl ? t.yl[i] : 0.0);
        const double dz = (double{t.z[i]} - c[2]) + (t.xl ? t.zl[i] : 0.0);
        const double xx = dx * dx, xy = dx * dy, xz = dx * dz, yy = dy * dy, yz = dy * dz, zz = dz * dz;
        const double m2[6] = {xx, xy, xz, yy, yz, zz};
        const double m3[10] = {xx * dx, xx * dy, xx * dz, xy * dy, xy * dz,
                               xz * dz, yy * dy, yy * dz, yz * dz, zz * dz};
        for (int a = 0; a < 3; ++a) {
            double v = e.f[a] + c1[a][0] * dx + c1[a][1] * dy + c1[a][2] * dz;
            for (int k = 0; k < 6; ++k) v += c2[a][k] * m2[k];
            for (int k = 0; k < 10; ++k) v += c3[a][k] * m3[k];
            out[a][i] += v;
        }
    }
}

void interaction_sum(const FloatPoints &t, const FloatPoints &s, float eps2, double *ox,
                     double *oy, double *oz, Precision precision) {
    if (kernel_in_use().load(std::memory_order_relaxed) == Kernel::avx512)
        interaction_sum_avx512(t, s, eps2, ox, oy, oz, precision);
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
