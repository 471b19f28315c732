// The float kernel of the interaction force (issue 7): for each target t the
// sum over sources s of w_s (t - s) / |t - s|, pairs with |t - s|^2 <= eps2
// adding nothing. Positions are float in a frame (origin, power-of-two scale)
// that puts the cloud in [-1, 1]^3: the unit vectors are scale free, so the
// frame only buys float its best resolution and rules out overflow.
//
// Each coordinate is two floats, hi + lo. One float resolves 2^-24 of the
// cloud: a tall flame (1e4 high, from a point emitter) has its newborns far
// closer than that, and their pairs then point wherever rounding sends them
// (dy rounded to 0 turns a vertical pair horizontal, at full strength). The
// difference (hi_s - hi_t) + (lo_s - lo_t) is exact in its first part for
// nearby points, so it keeps ~48 bits where it matters, for 6 more
// operations a pair.
//
// Each target's sum depends on its position and the source list alone: the
// same float partial sums over fixed blocks of sources, added into double in
// the same order, whichever targets share its call. So results are bit for
// bit the same however the targets are split into ranges or workers.
#pragma once
#include <cstdint>

namespace flame3d {

// Positions in the kernel's frame, hi and lo parts; w null: every weight is 1.
// Sources with xl null have no lo parts (distant ones, whose direction one
// float gets right): both sides then use hi alone, 6 operations less a pair.
struct FloatPoints {
    const float *x, *y, *z;
    const float *xl, *yl, *zl;
    const float *w;
    uint32_t n;
};

// The frame of a cloud with bounds [lo, hi]: p_float = (p - origin) * inv_scale.
struct FloatFrame {
    double origin[3];
    double inv_scale;  // a power of two: exact
    float eps2;        // eps^2 in the frame, at least resolution^2
    // Pairs closer than this (in the frame) count as coincident: hi + lo
    // tells points apart to ~2^-48, so their direction is still good to
    // 1/256 here; closer, a push in a direction of rounding would be worse
    // than none. Far below the model's eps in practice (1e-9 of the scene).
    static constexpr double resolution = 0x1p-40;

    static FloatFrame of_bounds(const double lo[3], const double hi[3], double eps);
    void split(double p, int axis, float *hi, float *lo) const {
        const double f = (p - origin[axis]) * inv_scale;
        *hi = static_cast<float>(f);
        *lo = static_cast<float>(f - static_cast<double>(*hi));
    }
};

// Sources are summed in float over blocks of this many, each block's sum
// added into double: 15x more accurate than one float sum over 1e4 sources,
// at no measurable cost.
constexpr uint32_t source_block = 128;

// How each pair's 1 / |t - s| is computed. full: to ~1e-7 (AVX-512: rsqrt14
// and one Newton step; portable: IEEE sqrt and divide). fast: to 2^-14 where
// the kernel has a faster estimate (AVX-512: rsqrt14 alone, a quarter fewer
// operations a pair); the portable kernel computes full either way. The
// estimate scales the three components alike, so a pair's direction is
// full's and only its length is off, by at most 2^-14 = 6.1e-5 of w: a
// target's sum is within 2^-14 of its sum of |w| of full's. For Barnes-Hut,
// whose approximation is 1e-3 to 1e-2 of that at theta 0.3 to 1.
enum class Precision { full, fast };

// out[t] += the sum for targets [0, targets.n) (targets.w unused).
void interaction_sum(const FloatPoints &targets, const FloatPoints &sources, float eps2,
                     double *ox, double *oy, double *oz, Precision precision = Precision::full);

// A local (Taylor) expansion, about a centre c, of the sum over sources far
// from c: with r0 = c - s, R = |r0|, n = r0 / R and t = c + d,
//   (t - s) / |t - s| ~ n + (d - n (n.d)) / R
//                       + (3 n (n.d)^2 - 2 d (n.d) - n |d|^2) / (2 R^2)
//                       + (d (3 (n.d)^2 - |d|^2) + n (3 (n.d) |d|^2 - 5 (n.d)^3)) / (2 R^3).
// Summed with weights, the first three terms follow from 23 sums: f = w n,
// a = w / R, b = (w / R) n n, v = (w / R^2) n, t = (w / R^2) n n n; the
// third-order term from 22 more, scaled by a length h: p = w h / R^3,
// s = p n n, u = p n n n n (symmetric: b and s in the order xx xy xz yy yz
// zz, t xxx xxy xxz xyy xyz xzz yyy yyz yzz zzz, u xxxx xxxy xxxz xxyy xxyz
// xxzz xyyy xyyz xyzz xzzz yyyy yyyz yyzz yzzz zzzz). With h at most R for
// every source (a group's half diagonal, its cells at least that far), the
// scaled sums stay within the range of v and t. h = 0: second order only.
// Accumulated once over a group's far cells and evaluated at each target, it
// replaces one pair a target and cell. For |d| <= q R (q < 1) over all its
// sources, a target's error is at most 2 q^3 / (1 - q) of its sum of |w| to
// second order, 2 q^4 / (1 - q) to third (the k-th coefficient in |d| / R of
// the unit vector is n P_k(-cos) + e P_(k-1)(-cos), Legendre polynomials, at
// most 2 long), and the expansion is at most 1 + q + q^2 / sqrt(3) (second
// order) or 1 + q + q^2 / sqrt(3) + q^3 / 2 (third) times the sum of |w|
// long (the largest each term can be: q, q^2 / sqrt(3), q^3 / 2).
// Zero-initialised: empty, second order. Set h before the first
// expansion_add; every expansion_add into one must use the same c and h.
struct LocalExpansion {
    double f[3], a, b[6], v[3], t[10];
    double h, p, s[6], u[15];
};

// Below this, eps2 is taken as this (FloatFrame's never is): w / R^2 stays
// far inside float's range.
constexpr float expansion_eps2_floor = 0x1p-80f;

// Adds the sources' sums about c (the kernel frame; c exact floats) to e;
// sources with |c - s|^2 <= eps2 add nothing, as pairs in interaction_sum.
// Like interaction_sum: float over blocks of source_block sources, each
// block's lanes added into e in double in a fixed order. So e depends on
// the source list alone, and a list cut at a multiple of source_block into
// two calls gives the same bits (cut elsewhere, the same up to rounding).
// Finite for weights up to 2^32 (a tree's counts), 2^8 inside float's range
// (with h at most |c - s|).
void expansion_add(const FloatPoints &sources, const float c[3], float eps2, LocalExpansion &e);

// out[i] += e at targets[i] (hi + lo), i in [0, targets.n): in double, from
// d = (t_hi - c) + t_lo (targets.w unused).
void expansion_apply(const LocalExpansion &e, const float c[3], const FloatPoints &targets,
                     double *ox, double *oy, double *oz);

// Which kernel interaction_sum runs. automatic: AVX-512 where the CPU has it.
enum class Kernel { automatic, portable, avx512 };
// For tests and benchmarks: not thread-safe against running sums. A kernel
// the CPU lacks falls back to portable.
void set_interaction_kernel(Kernel k);
Kernel interaction_kernel();  // the one in use, never automatic
const char *interaction_kernel_name();

// The implementations (one translation unit each). The AVX-512 one exists on
// x86-64 builds only; avx512_kernel_available() says whether it can run here.
void interaction_sum_portable(const FloatPoints &targets, const FloatPoints &sources, float eps2,
                              double *ox, double *oy, double *oz);
void interaction_sum_avx512(const FloatPoints &targets, const FloatPoints &sources, float eps2,
                            double *ox, double *oy, double *oz, Precision precision);
bool avx512_kernel_available();
// expansion_add's, chosen as interaction_sum's. They agree within 1e-6.
void expansion_add_portable(const FloatPoints &sources, const float c[3], float eps2,
                            LocalExpansion &e);
void expansion_add_avx512(const FloatPoints &sources, const float c[3], float eps2,
                          LocalExpansion &e);

}  // namespace flame3d
