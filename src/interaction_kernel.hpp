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

// out[t] += the sum for targets [0, targets.n) (targets.w unused).
void interaction_sum(const FloatPoints &targets, const FloatPoints &sources, float eps2,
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
                            double *ox, double *oy, double *oz);
bool avx512_kernel_available();

}  // namespace flame3d
